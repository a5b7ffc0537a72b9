"""The operator web client: static files served by the service; vendor files from npm."""
