# opsynth service image: multi-stage, CPU-only torch, runs as a non-root user.
# Build from the repository root:  docker build -f docker/Dockerfile -t opsynth .
# The web client's chart library, from the npm registry as pinned in package-lock.json.
FROM node:20-slim AS web
WORKDIR /web
COPY service/web/package.json service/web/package-lock.json ./
RUN npm ci --no-audit --no-fund

FROM python:3.11-slim AS build
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1
WORKDIR /src
RUN python -m venv /opt/venv
ENV PATH=/opt/venv/bin:$PATH
# CPU build of torch first, pinned as in pyproject, so nothing pulls a CUDA build.
# (Override TORCH_INDEX_URL to use a mirror that carries the CPU wheels.)
ARG TORCH_INDEX_URL=https://download.pytorch.org/whl/cpu
RUN pip install --index-url "$TORCH_INDEX_URL" "torch==2.13.0"
COPY pyproject.toml README.md ./
COPY simulator simulator
COPY knowledge knowledge
COPY planner planner
COPY agent agent
COPY service service
COPY benchmarks benchmarks
RUN pip install ".[postgres,ray]"
# the installed service serves /vendor from service/web/node_modules beside its package
COPY --from=web /web/node_modules /opt/venv/lib/python3.11/site-packages/service/web/node_modules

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
HEALTHCHECK --interval=30s --timeout=5s CMD python -c "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/health', timeout=4)"
CMD ["opsynth", "serve", "--host", "0.0.0.0", "--port", "8000"]
