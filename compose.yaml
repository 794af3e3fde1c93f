# PostgreSQL and two lowerbound instances sharing it: games, tournaments and their
# leaderboards are in the one database, and the two instances share every tournament (each
# game is played by one of them). Start with `docker compose up --build`; the instances
# answer on http://localhost:8081 and http://localhost:8082.
#
# Any load balancer may go in front: every instance answers every request of every game as
# one server would. Each instance is healthy while its /readyz answers 200 (the store takes a
# write); Prometheus scrapes /metrics on each.

x-lowerbound: &lowerbound
  build: .
  environment:
    LOWERBOUND_LISTEN: 0.0.0.0:8080
    LOWERBOUND_DATABASE_URL: postgres://lowerbound:lowerbound@postgres:5432/lowerbound
  depends_on:
    postgres:
      condition: service_healthy
  healthcheck:
    test: ["CMD", "lowerbound", "probe", "http://127.0.0.1:8080/readyz"]
    interval: 5s
    timeout: 5s
    retries: 3
    start_period: 10s
  restart: unless-stopped

services:
  postgres:
    image: postgres:17
    environment:
      POSTGRES_USER: lowerbound
      POSTGRES_PASSWORD: lowerbound
      POSTGRES_DB: lowerbound
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U lowerbound -d lowerbound"]
      interval: 2s
      timeout: 5s
      retries: 30

  lowerbound-1:
    <<: *lowerbound
    ports:
      - "8081:8080"

  lowerbound-2:
    <<: *lowerbound
    ports:
      - "8082:8080"

volumes:
  pgdata:
