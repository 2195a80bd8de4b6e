"""The HTTP service of grasp-planner (FastAPI) and its Python client.

* :func:`api.web.app.create_app` builds the app (``uvicorn api.web.app:create_app --factory``) from the
  routers of :mod:`api.web.routers` (one per resource) and what :mod:`api.web.deps` injects;
* :mod:`api.work.jobs` runs background jobs of the kinds in :mod:`api.work.kinds`, :mod:`api.core.store` keeps them
  (SQLAlchemy, SQLite by default), :mod:`api.work.results` serves their results;
* :mod:`api.core.config` reads the settings (``GRASP_PLANNER_*``);
* :class:`api.client.PlannerClient` talks to a running service;
* :mod:`api.contract.models` holds the request and response models both sides share.

Library users who do not need a server call :func:`planner.plan` and :func:`planner.verify`
directly. This module imports nothing heavy, so worker processes start fast.
"""
