# The Adaptive Control Lab as one image: `docker run -p 8000:8000 adaptlab`, then open
# http://localhost:8000. Everything (Python packages, browser libraries, the compiled
# simulation core) is installed at build time: a classroom needs no internet at run time.
#
# tests/test_docker_steps.py replays the ENV and RUN lines of this file in a fresh
# virtual environment (no Docker engine needed); keep each step a plain shell command.
#
# ADAPTLAB_WORKERS=2: two server processes share the port, one per core of the 2-core
# classroom server that bench/load.py targets (100 students at 30 frames/s).
FROM python:3.11-slim

ENV PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    NUMBA_CACHE_DIR=/app/.numba-cache \
    ADAPTLAB_DATA_DIR=/app/data \
    ADAPTLAB_WORKERS=2

# Node.js and npm only to install the browser libraries (uPlot, KaTeX, marked), which
# the wheel then carries.
RUN apt-get update && apt-get install -y --no-install-recommends nodejs npm && rm -rf /var/lib/apt/lists/*

WORKDIR /app

# The sources go to /app/src only to build the wheel: the image runs the installed
# package (lessons, pages and browser libraries inside it), like any `pip install`.
COPY package.json package-lock.json /app/src/
RUN cd /app/src && npm ci --omit=dev --no-audit --no-fund --loglevel=error

COPY pyproject.toml setup.py MANIFEST.in README.md LICENSE /app/src/
COPY adaptlab /app/src/adaptlab
COPY sim /app/src/sim
COPY server /app/src/server
COPY lessons /app/src/lessons
COPY static /app/src/static
RUN pip install build && python -m build --wheel --outdir /app/wheel /app/src && pip install /app/wheel/adaptlab-*.whl && rm -rf /app/src /app/wheel

# Compile (numba) and cache the simulation core: run every bundled lesson for a moment
# headless, so the first student does not wait for the compiler.
RUN mkdir -p /app/.numba-cache && adaptlab lessons init /app/warmup > /dev/null && for lesson in /app/warmup/*.yaml; do adaptlab run "$lesson" --duration 0.05 > /dev/null || exit 1; done && rm -rf /app/warmup

# Run as an unprivileged user; the compile cache stays readable, the data writable.
RUN mkdir -p /app/data
RUN useradd --create-home --uid 1000 lab && chown -R lab /app/.numba-cache /app/data
# The classroom's data (students, attempts, the cookie key: docs/exercises.md) lives on a
# volume, so a new image or container keeps every student's progress (declared after
# the chown: Docker discards changes made to a volume's directory once it is declared):
#   docker run -p 8000:8000 -v adaptlab-data:/app/data adaptlab
VOLUME ["/app/data"]
USER lab

EXPOSE 8000
CMD ["adaptlab", "serve", "--host", "0.0.0.0", "--port", "8000"]
