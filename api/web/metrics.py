"""``GET /metrics``: the service's state in the Prometheus text format (prometheus_client).

Per process (each uvicorn process and each replica is scraped on its own; a job's state is the
store's, so every replica reports the same job counts):

================================================ ===========================================
``grasp_planner_requests_total``                 requests by HTTP method, route template, status
``grasp_planner_request_duration_seconds``       their latency (histogram), by method and route
``grasp_planner_plans_total``                    ``/v1/plan`` answers by status and planner method
``grasp_planner_jobs``                           jobs in the store by state (queued, running, ...)
``grasp_planner_job_queue_depth``                queued jobs (the same number as state="queued")
``grasp_planner_pool_workers``                   worker processes by pool (solver, analysis, jobs)
``grasp_planner_pool_busy`` / ``_pool_waiting``  calls computing / waiting, by pool
``grasp_planner_worker_restarts_total``          workers killed (a deadline, a crash) and replaced
================================================ ===========================================

Each app has its own registry (several apps in one process, as in the tests, do not share one).
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Iterator
from typing import Any

from prometheus_client import CollectorRegistry, Counter, Histogram, generate_latest
from prometheus_client.core import CounterMetricFamily, GaugeMetricFamily
from prometheus_client.registry import Collector

from ..core.pool import WorkerPool
from ..core.store import STATUSES

#: the format's media type
CONTENT_TYPE = "text/plain; version=0.0.4; charset=utf-8"
#: latency buckets, seconds: a plan answers in milliseconds, a solve may take its whole limit
BUCKETS = (0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1.0, 2.5, 5.0, 10.0, 30.0, 60.0, 120.0, 300.0)


class _Pools(Collector):
    """Read at scrape time: the pools' load and restarts, the store's job counts (fetched before
    :func:`generate_latest` runs, in a thread: the store is synchronous)."""

    def __init__(self, pools: Callable[[], dict[str, WorkerPool | None]]) -> None:
        self.pools = pools
        self.job_counts: dict[str, int] = {}

    def collect(self) -> Iterator[Any]:
        workers = GaugeMetricFamily("grasp_planner_pool_workers", "worker processes", labels=["pool"])
        busy = GaugeMetricFamily("grasp_planner_pool_busy", "calls being computed", labels=["pool"])
        waiting = GaugeMetricFamily("grasp_planner_pool_waiting", "calls waiting for a worker", labels=["pool"])
        restarts = CounterMetricFamily("grasp_planner_worker_restarts", "workers killed and replaced",
                                       labels=["pool"])
        for name, pool in self.pools().items():
            if pool is None:  # the job workers start with the first job
                continue
            workers.add_metric([name], pool.size)
            busy.add_metric([name], pool.busy)
            waiting.add_metric([name], pool.waiting)
            restarts.add_metric([name], pool.restarts)
        jobs = GaugeMetricFamily("grasp_planner_jobs", "jobs in the store by state", labels=["state"])
        for state in STATUSES:
            jobs.add_metric([state], self.job_counts.get(state, 0))
        yield from (workers, busy, waiting, restarts, jobs)
        yield GaugeMetricFamily("grasp_planner_job_queue_depth", "queued jobs", value=self.job_counts.get("queued", 0))


class Metrics:
    """The app's metrics: :meth:`observe` is called once per request (by :class:`api.core.logging.RequestLog`),
    :meth:`render` answers a scrape."""

    def __init__(self, pools: Callable[[], dict[str, WorkerPool | None]], job_counts: Callable[[], dict[str, int]]):
        self.registry = CollectorRegistry(auto_describe=True)
        self.requests = Counter("grasp_planner_requests", "HTTP requests", ["method", "endpoint", "status"],
                                registry=self.registry)
        self.latency = Histogram("grasp_planner_request_duration_seconds", "HTTP request latency",
                                 ["method", "endpoint"], buckets=BUCKETS, registry=self.registry)
        self.plans = Counter("grasp_planner_plans", "POST /v1/plan answers", ["status", "method"],
                             registry=self.registry)
        self._pools = _Pools(pools)
        self.registry.register(self._pools)
        self._job_counts = job_counts

    def observe(self, method: str, endpoint: str, status: int | None, seconds: float, state: dict[str, Any]) -> None:
        """One finished request (``status`` None: the client went away before an answer)."""
        self.requests.labels(method, endpoint, str(status) if status is not None else "none").inc()
        self.latency.labels(method, endpoint).observe(seconds)
        if state.get("planner_status") is not None:
            self.plans.labels(state["planner_status"], state.get("planner_method") or "").inc()

    async def render(self) -> bytes:
        self._pools.job_counts = await asyncio.to_thread(self._job_counts)
        return generate_latest(self.registry)
