# magsea: the design studio, API and bench dashboard in one image.
# Build from the repository root:  docker build -f docker/Dockerfile -t magsea .
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 \
    PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    MAGSEA_DATA_DIR=/data \
    MAGSEA_MIGRATIONS_DIR=/app/alembic \
    MAGSEA_FRONTEND_DIR=/app/frontend

WORKDIR /app
COPY pyproject.toml README.md alembic.ini ./
COPY backend ./backend
RUN pip install .
COPY alembic ./alembic
COPY frontend ./frontend

# Run unprivileged; the SQLite file lives in the /data volume. The dialout group may
# open USB serial devices passed in with --device (the bench).
RUN useradd --create-home --groups dialout magsea \
    && mkdir -p /data && chown magsea:magsea /data
USER magsea
VOLUME ["/data"]
EXPOSE 8000

HEALTHCHECK --interval=30s --timeout=5s --start-period=20s \
    CMD python -c "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/health', timeout=4)"

# Inside the container the server listens on all interfaces; compose publishes the
# port on the host's loopback only. Set MAGSEA_API_TOKEN before publishing it wider.
CMD ["magsea", "serve", "--host", "0.0.0.0", "--port", "8000"]
