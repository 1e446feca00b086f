# usd-xform HTTP service: docker build -t usd-xform . && docker run -p 8000:8000 usd-xform
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    USD_XFORM_HOST=0.0.0.0 \
    USD_XFORM_PORT=8000

RUN useradd --create-home --uid 10001 --shell /usr/sbin/nologin usdxform

WORKDIR /opt/usd-xform
COPY pyproject.toml README.md ./
COPY usd_xform ./usd_xform
COPY service ./service
RUN pip install . && rm -rf /opt/usd-xform/build

USER usdxform
WORKDIR /home/usdxform
EXPOSE 8000

HEALTHCHECK --interval=30s --timeout=5s --start-period=30s --retries=3 \
    CMD ["python", "-c", "import os, urllib.request; urllib.request.urlopen('http://127.0.0.1:%s/healthz' % os.environ.get('USD_XFORM_PORT', '8000'), timeout=4)"]

# usd-xform serve execs uvicorn (service.main:app), which becomes PID 1 and stops on SIGTERM.
CMD ["usd-xform", "serve"]
