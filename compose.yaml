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
    healthcheck:
      test: ["CMD", "python", "-c", "import sys, urllib.request; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:8000/health', timeout=4).status == 200 else 1)"]
      interval: 30s
      timeout: 5s
      start_period: 30s
      retries: 3
    restart: unless-stopped
