# opsynth service image: multi-stage, CPU-only torch, runs as a non-root user.
# Build from the repository root:  docker build -f docker/Dockerfile -t opsynth .
# (docker/Dockerfile.dockerignore keeps node_modules, venvs and build output of the build
# machine out of the context: the image gets only what the lockfiles pin.)

# The web client's chart library and the Swagger UI of /docs, from the npm registry as pinned
# in package-lock.json; no install scripts run.
FROM node:20-slim AS web
WORKDIR /web
COPY service/web/package.json service/web/package-lock.json ./
RUN npm ci --ignore-scripts --no-audit --no-fund

FROM python:3.11-slim AS build
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1
WORKDIR /src
RUN python -m venv /opt/venv
ENV PATH=/opt/venv/bin:$PATH
# CPU build of torch first, pinned by constraints.txt (the package metadata holds a range), so
# nothing pulls a CUDA build. (Override TORCH_INDEX_URL to use a mirror with the CPU wheels.)
ARG TORCH_INDEX_URL=https://download.pytorch.org/whl/cpu
COPY constraints.txt ./
RUN pip install --index-url "$TORCH_INDEX_URL" -c constraints.txt torch
COPY pyproject.toml setup.py README.md ./
# the top-level folders install as opsynth.<name> (pyproject's package-dir)
COPY opsynth opsynth
COPY simulator simulator
COPY knowledge knowledge
COPY planner planner
COPY agent agent
COPY service service
COPY benchmarks benchmarks
# setup.py's build step checks these against package-lock.json and copies the named files into
# the wheel (opsynth/service/web/vendor/); node_modules itself never reaches site-packages.
COPY --from=web /web/node_modules service/web/node_modules
RUN pip wheel --no-deps --wheel-dir /dist . \
    && pip install -c constraints.txt "$(ls /dist/opsynth-*.whl)[postgres,ray]"

FROM python:3.11-slim
RUN useradd --create-home --uid 10001 opsynth
COPY --from=build /opt/venv /opt/venv
ENV PATH=/opt/venv/bin:$PATH \
    OPSYNTH_DATA_DIR=/var/lib/opsynth \
    PYTHONUNBUFFERED=1
RUN mkdir -p /var/lib/opsynth && chown opsynth:opsynth /var/lib/opsynth
USER opsynth
WORKDIR /home/opsynth
EXPOSE 8000
VOLUME ["/var/lib/opsynth"]
HEALTHCHECK --interval=30s --timeout=5s CMD python -c "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/health/ready', timeout=4)"
CMD ["opsynth", "serve", "--host", "0.0.0.0", "--port", "8000"]
