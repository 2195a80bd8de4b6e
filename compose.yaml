# the replicas of the "scale" profile: one store (PostgreSQL) and one Dask cluster for both
x-replica: &replica
  build: .
  image: grasp-planner:latest
  profiles: ["scale"]
  environment:
    GRASP_PLANNER_TOKEN: ${GRASP_PLANNER_TOKEN:-}
    GRASP_PLANNER_TOKENS: ${GRASP_PLANNER_TOKENS:-}
    GRASP_PLANNER_DATA_DIR: /data
    GRASP_PLANNER_DATABASE_URL: postgresql+psycopg://grasp:${GRASP_PLANNER_PG_PASSWORD:-grasp}@postgres:5432/grasp
    GRASP_PLANNER_DASK_SCHEDULER: tcp://scheduler:8786
    GRASP_PLANNER_RUNNING_JOBS: ${GRASP_PLANNER_RUNNING_JOBS:-1}
  depends_on:
    postgres:
      condition: service_healthy
    scheduler:
      condition: service_started
  healthcheck:
    test: ["CMD", "python", "-c", "import sys, urllib.request; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:8000/health', timeout=4).status == 200 else 1)"]
    interval: 30s
    timeout: 5s
    start_period: 30s
    retries: 3
  restart: unless-stopped

services:
  planner:
    build: .
    image: grasp-planner:latest
    # a lasting host name: a re-created container is the same service instance and takes its
    # running jobs back at once (GRASP_PLANNER_INSTANCE_ID is made of it)
    hostname: grasp-planner
    ports:
      - "8000:8000"
    environment:
      GRASP_PLANNER_TOKEN: ${GRASP_PLANNER_TOKEN:-}
      GRASP_PLANNER_TOKENS: ${GRASP_PLANNER_TOKENS:-}
      GRASP_PLANNER_ALLOWED_HOSTS: ${GRASP_PLANNER_ALLOWED_HOSTS:-localhost,127.0.0.1}
      GRASP_PLANNER_WORKERS: ${GRASP_PLANNER_WORKERS:-2}
      GRASP_PLANNER_QUEUE: ${GRASP_PLANNER_QUEUE:-4}
      GRASP_PLANNER_LIGHT_WORKERS: ${GRASP_PLANNER_LIGHT_WORKERS:-1}
      GRASP_PLANNER_LIGHT_MAX_COST: ${GRASP_PLANNER_LIGHT_MAX_COST:-200}
      GRASP_PLANNER_LIGHT_TIME_CAP: ${GRASP_PLANNER_LIGHT_TIME_CAP:-2}
      GRASP_PLANNER_HEAVY_QUEUE: ${GRASP_PLANNER_HEAVY_QUEUE:-2}
      GRASP_PLANNER_MAX_TIME_LIMIT: ${GRASP_PLANNER_MAX_TIME_LIMIT:-60}
      GRASP_PLANNER_MAX_BODY: ${GRASP_PLANNER_MAX_BODY:-262144}
      GRASP_PLANNER_ANALYSIS_WORKERS: ${GRASP_PLANNER_ANALYSIS_WORKERS:-1}
      GRASP_PLANNER_ANALYSIS_TIME_LIMIT: ${GRASP_PLANNER_ANALYSIS_TIME_LIMIT:-10}
      GRASP_PLANNER_MAX_ANALYSIS_WORK: ${GRASP_PLANNER_MAX_ANALYSIS_WORK:-8000000}
      GRASP_PLANNER_REQUEST_TIMEOUT: ${GRASP_PLANNER_REQUEST_TIMEOUT:-30}
      GRASP_PLANNER_HEADER_TIMEOUT: ${GRASP_PLANNER_HEADER_TIMEOUT:-5}
      GRASP_PLANNER_KEEP_ALIVE: ${GRASP_PLANNER_KEEP_ALIVE:-5}
      GRASP_PLANNER_MAX_CONNECTIONS: ${GRASP_PLANNER_MAX_CONNECTIONS:-512}
      GRASP_PLANNER_DATA_DIR: ${GRASP_PLANNER_DATA_DIR:-/data}
      GRASP_PLANNER_DATABASE_URL: ${GRASP_PLANNER_DATABASE_URL:-}
      GRASP_PLANNER_JOB_WORKERS: ${GRASP_PLANNER_JOB_WORKERS:-2}
      GRASP_PLANNER_RUNNING_JOBS: ${GRASP_PLANNER_RUNNING_JOBS:-1}
      GRASP_PLANNER_MAX_QUEUED_JOBS: ${GRASP_PLANNER_MAX_QUEUED_JOBS:-16}
      GRASP_PLANNER_MAX_SWEEP_POINTS: ${GRASP_PLANNER_MAX_SWEEP_POINTS:-100000}
      GRASP_PLANNER_MAX_JOB_SECONDS: ${GRASP_PLANNER_MAX_JOB_SECONDS:-100000}
      GRASP_PLANNER_JOB_MEMORY_MB: ${GRASP_PLANNER_JOB_MEMORY_MB:-512}
      GRASP_PLANNER_MAX_QUEUED_PER_OWNER: ${GRASP_PLANNER_MAX_QUEUED_PER_OWNER:-8}
      GRASP_PLANNER_MAX_RUNNING_PER_OWNER: ${GRASP_PLANNER_MAX_RUNNING_PER_OWNER:-2}
      GRASP_PLANNER_MAX_DESIGN_EVALUATIONS: ${GRASP_PLANNER_MAX_DESIGN_EVALUATIONS:-20000}
      GRASP_PLANNER_MAX_CATALOG_K: ${GRASP_PLANNER_MAX_CATALOG_K:-12}
      GRASP_PLANNER_JOB_TTL: ${GRASP_PLANNER_JOB_TTL:-604800}
      GRASP_PLANNER_JOB_STALE_AFTER: ${GRASP_PLANNER_JOB_STALE_AFTER:-30}
      GRASP_PLANNER_INSTANCE_ID: ${GRASP_PLANNER_INSTANCE_ID:-}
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

  # --- docker compose --profile scale up: PostgreSQL, a Dask scheduler and worker, and two
  # service replicas on ports 8001 and 8002 sharing the store and the cluster (README, "Jobs")
  postgres:
    image: postgres:15
    profiles: ["scale"]
    environment:
      POSTGRES_USER: grasp
      POSTGRES_PASSWORD: ${GRASP_PLANNER_PG_PASSWORD:-grasp}
      POSTGRES_DB: grasp
    volumes:
      - pg-data:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD", "pg_isready", "-U", "grasp", "-d", "grasp"]
      interval: 5s
      timeout: 5s
      retries: 10
    restart: unless-stopped

  scheduler:
    build: .
    image: grasp-planner:latest
    profiles: ["scale"]
    # the scheduler runs what its clients send: on the compose network only, its dashboard in the container
    command: ["dask", "scheduler", "--host", "0.0.0.0", "--port", "8786", "--dashboard-address", "127.0.0.1:8787"]
    restart: unless-stopped

  dask-worker:
    build: .
    image: grasp-planner:latest
    profiles: ["scale"]
    command: ["dask", "worker", "tcp://scheduler:8786", "--nthreads", "1", "--nworkers", "2",
              "--local-directory", "/tmp", "--dashboard-address", "127.0.0.1:0"]
    depends_on:
      - scheduler
    restart: unless-stopped

  replica-1:
    <<: *replica
    hostname: grasp-planner-1
    ports:
      - "8001:8000"
    volumes:
      - replica-1-data:/data

  replica-2:
    <<: *replica
    hostname: grasp-planner-2
    ports:
      - "8002:8000"
    volumes:
      - replica-2-data:/data

volumes:
  planner-data:
  pg-data:
  replica-1-data:
  replica-2-data:
