services:
  planner:
    build: .
    image: grasp-planner:latest
    ports:
      - "8000:8000"
    environment:
      GRASP_PLANNER_TOKEN: ${GRASP_PLANNER_TOKEN:-}
      GRASP_PLANNER_WORKERS: ${GRASP_PLANNER_WORKERS:-2}
      GRASP_PLANNER_QUEUE: ${GRASP_PLANNER_QUEUE:-4}
      GRASP_PLANNER_MAX_TIME_LIMIT: ${GRASP_PLANNER_MAX_TIME_LIMIT:-60}
      GRASP_PLANNER_MAX_BODY: ${GRASP_PLANNER_MAX_BODY:-262144}
      GRASP_PLANNER_DATA_DIR: ${GRASP_PLANNER_DATA_DIR:-/data}
      GRASP_PLANNER_DATABASE_URL: ${GRASP_PLANNER_DATABASE_URL:-}
      GRASP_PLANNER_JOB_WORKERS: ${GRASP_PLANNER_JOB_WORKERS:-2}
      GRASP_PLANNER_RUNNING_JOBS: ${GRASP_PLANNER_RUNNING_JOBS:-1}
      GRASP_PLANNER_MAX_QUEUED_JOBS: ${GRASP_PLANNER_MAX_QUEUED_JOBS:-16}
      GRASP_PLANNER_MAX_SWEEP_POINTS: ${GRASP_PLANNER_MAX_SWEEP_POINTS:-100000}
      GRASP_PLANNER_MAX_CATALOG_K: ${GRASP_PLANNER_MAX_CATALOG_K:-10}
      GRASP_PLANNER_JOB_TTL: ${GRASP_PLANNER_JOB_TTL:-604800}
      GRASP_PLANNER_JOB_STALE_AFTER: ${GRASP_PLANNER_JOB_STALE_AFTER:-30}
      GRASP_PLANNER_DASK_SCHEDULER: ${GRASP_PLANNER_DASK_SCHEDULER:-}
    volumes:
      - planner-data:/data
    healthcheck:
      test: ["CMD", "python", "-c", "import sys, urllib.request; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:8000/health', timeout=4).status == 200 else 1)"]
      interval: 30s
      timeout: 5s
      start_period: 30s
      retries: 3
    restart: unless-stopped

volumes:
  planner-data:
