"""The REST API (FastAPI): one router per resource, assembled in ``service.api.main``."""
