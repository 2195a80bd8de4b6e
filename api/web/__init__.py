"""The web layer: the FastAPI app, its routers and middleware, the metrics and the uvicorn server."""
