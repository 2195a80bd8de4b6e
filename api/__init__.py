"""The HTTP service of grasp-planner (FastAPI) and its Python client.

* :func:`api.app.create_app` builds the app (``uvicorn api.app:create_app --factory``) from the
  routers of :mod:`api.routers` (one per resource) and what :mod:`api.deps` injects;
* :mod:`api.jobs` runs background jobs of the kinds in :mod:`api.kinds`, :mod:`api.store` keeps them
  (SQLAlchemy, SQLite by default), :mod:`api.results` serves their results;
* :mod:`api.config` reads the settings (``GRASP_PLANNER_*``);
* :class:`api.client.PlannerClient` talks to a running service;
* :mod:`api.models` holds the request and response models both sides share.

Library users who do not need a server call :func:`planner.plan` and :func:`planner.verify`
directly. This module imports nothing heavy, so worker processes start fast.
"""
