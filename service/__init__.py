"""The usd-xform HTTP service: the library's operations over HTTP.

A FastAPI skin in the layout of full-stack-fastapi-template: :mod:`service.main`
builds the app, :mod:`service.api.routes` holds one thin router per resource,
:mod:`service.api.deps` the ``Annotated`` dependencies and :mod:`service.core.config`
the settings.  Every USD file is opened in a worker process of
:mod:`service.workers` running the functions of :mod:`service.jobs`; the server
process itself never imports ``pxr`` or numpy.
"""
