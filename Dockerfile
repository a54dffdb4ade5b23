# helidyn service image.  Mirrors the tested install: the package (not editable) with the web extra.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1
WORKDIR /src
COPY pyproject.toml README.md ./
COPY helidyn ./helidyn
RUN pip install ".[web]" && useradd --create-home --uid 10001 helidyn
USER helidyn
WORKDIR /home/helidyn

# Until the web service lands, the image runs the demo; the API issue switches this to
# `helidyn serve --host 0.0.0.0` with EXPOSE 8000 and a HEALTHCHECK on /api/health.
CMD ["helidyn", "demo"]
