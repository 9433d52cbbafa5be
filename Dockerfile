# syntax=docker/dockerfile:1
# One image for the bridge, the emulator and the end-to-end runner (they differ by command).
ARG BASE_IMAGE=python:3.11-slim

FROM ${BASE_IMAGE} AS build
WORKDIR /src
COPY pyproject.toml README.md ./
COPY vplus_bridge ./vplus_bridge
COPY emulator ./emulator
COPY vplus_programs ./vplus_programs
RUN python3 -m venv /opt/venv \
 && /opt/venv/bin/pip install --no-cache-dir ".[test]"

FROM ${BASE_IMAGE} AS runtime
RUN (getent group app || groupadd --system app) && (id -u app 2>/dev/null || useradd --system --gid app --home-dir /app --create-home app)
COPY --from=build /opt/venv /opt/venv
WORKDIR /app
COPY tests ./tests
COPY pyproject.toml ./
# The core's numba kernels are compiled once here, into a cache the app user can read.
ENV NUMBA_CACHE_DIR=/opt/numba-cache
RUN mkdir -p /data /opt/numba-cache \
 && /opt/venv/bin/python -c "from vplus_bridge.core.planner import warm_up; warm_up()" \
 && chown -R app:app /data /app /opt/numba-cache
USER app
ENV PATH=/opt/venv/bin:$PATH PYTHONUNBUFFERED=1 VPLUS_BRIDGE_DATABASE_PATH=/data/vplus-bridge.sqlite3
EXPOSE 8000 8100
CMD ["vplus-bridge", "serve", "--host", "0.0.0.0", "--port", "8000"]
