# The service with PostgreSQL storage:  docker compose -f docker/compose.yaml up --build
services:
  db:
    image: postgres:16
    environment:
      POSTGRES_USER: opsynth
      POSTGRES_PASSWORD: opsynth
      POSTGRES_DB: opsynth
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U opsynth"]
      interval: 5s
      retries: 10
  opsynth:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    depends_on:
      db:
        condition: service_healthy
    environment:
      OPSYNTH_DATABASE_URL: postgresql+psycopg://opsynth:opsynth@db:5432/opsynth
      OPSYNTH_WORKERS: "2"
      # the Host names clients use (a name other than these gets a 400); add the plant LAN's
      OPSYNTH_ALLOWED_HOSTS: '["localhost", "127.0.0.1", "::1"]'
    ports:
      - "127.0.0.1:8000:8000"
    volumes:
      - artifacts:/var/lib/opsynth
volumes:
  pgdata:
  artifacts:
