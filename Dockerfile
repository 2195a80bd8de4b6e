# grasp-planner service: docker build -t grasp-planner . && docker run -p 8000:8000 grasp-planner
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

WORKDIR /app

# runtime dependencies only (no test extra; the postgres extra, psycopg, for a PostgreSQL job
# store), at the versions locked in constraints.txt; the problems/*.json are package data
COPY pyproject.toml README.md constraints.txt ./
COPY planner ./planner
COPY api ./api
COPY problems ./problems
RUN pip install -c constraints.txt ".[postgres]" \
    && useradd --create-home --uid 10001 planner \
    && mkdir /data && chown planner /data

# the job store (SQLite) and cancellation flags: mount a volume here (compose.yaml does)
ENV GRASP_PLANNER_DATA_DIR=/data
VOLUME ["/data"]

# /app stays root-owned and read-only for the service; problems/ is there as files too, for
# "docker compose run --rm planner grasp-planner solve problems/<file>.json"
USER 10001

EXPOSE 8000
HEALTHCHECK --interval=30s --timeout=5s --start-period=30s --retries=3 \
    CMD ["python", "-c", "import sys, urllib.request; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:8000/health', timeout=4).status == 200 else 1)"]

# grasp-planner serve: uvicorn with the request timeout and connection limits of the settings
CMD ["grasp-planner", "serve", "--host", "0.0.0.0", "--port", "8000"]
