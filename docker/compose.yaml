# magsea with Docker Compose (run from the repository root):
#
#   docker compose -f docker/compose.yaml up --build
#       the studio on http://127.0.0.1:8000, SQLite in the named volume magsea-data
#
#   MAGSEA_DATABASE_URL=postgresql+psycopg://magsea:magsea@postgres:5432/magsea \
#     docker compose -f docker/compose.yaml --profile postgres up --build
#       the same app on a PostgreSQL server (volume magsea-pg)
#
# The bench board: add `devices: ["/dev/ttyACM0:/dev/ttyACM0"]` to the magsea service
# and set MAGSEA_SERIAL_DEVICE=/dev/ttyACM0 (the emulator runs when none is given).
name: magsea

services:
  magsea:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: magsea:latest
    ports:
      - "127.0.0.1:8000:8000"
    environment:
      MAGSEA_DATA_DIR: /data
      MAGSEA_DATABASE_URL: ${MAGSEA_DATABASE_URL:-}
      MAGSEA_API_TOKEN: ${MAGSEA_API_TOKEN:-}
      MAGSEA_SERIAL_DEVICE: ${MAGSEA_SERIAL_DEVICE:-}
    volumes:
      - magsea-data:/data
    restart: unless-stopped

  postgres:
    image: postgres:15
    profiles: ["postgres"]
    environment:
      POSTGRES_USER: magsea
      POSTGRES_PASSWORD: magsea
      POSTGRES_DB: magsea
    volumes:
      - magsea-pg:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U magsea -d magsea"]
      interval: 5s
      timeout: 5s
      retries: 10
    restart: unless-stopped

volumes:
  magsea-data:
  magsea-pg:
