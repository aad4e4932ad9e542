# One-host use: `docker compose up --build`, then open http://localhost:8080/
services:
  plantbranch:
    build: .
    image: plantbranch:0.1.0
    ports:
      - "8080:8080"
    environment:
      PLANTBRANCH_WORKERS: "2"
      PLANTBRANCH_QUEUE: "4"
      PLANTBRANCH_TIMEOUT_MS: "30000"
      PLANTBRANCH_BODY_TIMEOUT_MS: "60000"
      PLANTBRANCH_HEADER_TIMEOUT_MS: "10000"
      PLANTBRANCH_LOG_FORMAT: json
    read_only: true
    cap_drop: [ALL]
    security_opt: ["no-new-privileges:true"]
    stop_grace_period: 105s
    restart: unless-stopped
