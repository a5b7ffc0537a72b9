// Starts Swagger UI on /docs (service/api/routes/docs.py). A file, not an inline script: the
// page's Content-Security-Policy allows scripts from this service only. The OpenAPI URL comes
// from the script element's data-openapi-url attribute.
"use strict";

(function startSwaggerUi() {
  const openapiUrl = document.currentScript.dataset.openapiUrl;
  window.ui = SwaggerUIBundle({
    url: openapiUrl,
    dom_id: "#swagger-ui",
    layout: "BaseLayout",
    deepLinking: true,
    showExtensions: true,
    showCommonExtensions: true,
    // no badge from validator.swagger.io: nothing leaves the plant network
    validatorUrl: null,
    presets: [SwaggerUIBundle.presets.apis, SwaggerUIBundle.SwaggerUIStandalonePreset],
  });
})();
