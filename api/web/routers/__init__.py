"""One router per resource; :func:`api.web.app.create_app` mounts the ``/v1`` ones under the token."""
