# helidyn service image.  It does exactly what tests/api/test_wheel.py checks: install the
# package (not editable) with the web extra, then `helidyn serve`.
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1
WORKDIR /src
COPY pyproject.toml README.md ./
COPY helidyn ./helidyn
COPY app ./app
COPY static ./static
RUN pip install ".[web]" \
    && useradd --create-home --uid 10001 helidyn \
    && rm -rf /src
USER helidyn
WORKDIR /home/helidyn
ENV HELIDYN_DATA_DIR=/home/helidyn/data

EXPOSE 8000
HEALTHCHECK --interval=30s --timeout=5s --start-period=20s --retries=3 \
    CMD python -c "import urllib.request, sys; sys.exit(0 if urllib.request.urlopen('http://127.0.0.1:8000/api/health', timeout=4).status == 200 else 1)"
CMD ["helidyn", "serve", "--host", "0.0.0.0", "--port", "8000"]
