"""The service's base: settings, logging, the worker pool, the job store and the bundled examples."""
