# Each CAIR-rs service in its own container, wired by the services' environment
# variables. `cair serve` runs the same services in one process without any of this.
#   docker compose up --build        # the robot clients call port 5000 (5005: the 2024 client with openai = True)
#
# Only the Hub is published. The other services sit on an internal network with no route
# out and no published port: nothing outside the compose project reaches the voice
# profiles (Registration) or the Audio Recorder. Every service runs as an unprivileged
# user (CAIR_UID:CAIR_GID, default 10001), has a health check on GET /health, and answers
# only Host names it is told (CAIR_ALLOWED_HOSTS; IP literals always pass).
# CAIR_INSECURE: the services listen on 0.0.0.0 inside their containers; without an auth
# file they must be told so. For sites and tokens, mount a file (`cair auth token` makes
# its lines) and set CAIR_AUTH_FILE on the hub, registration and audio-recorder, e.g.
#   volumes: ["./sites.toml:/etc/cair/sites.toml:ro"]  CAIR_AUTH_FILE: /etc/cair/sites.toml
# Keep the published port on a trusted network otherwise (CAIR_HUB_BIND, default 127.0.0.1).
x-cair: &cair
  build: .
  image: cair-rs:latest
  restart: unless-stopped
  user: "${CAIR_UID:-10001}:${CAIR_GID:-10001}"
  read_only: true
  tmpfs: ["/tmp"]
  security_opt: ["no-new-privileges:true"]
  cap_drop: [ALL]
  networks: [internal]
  environment: &env
    CAIR_HOST: 0.0.0.0
    CAIR_INSECURE: "true"
    RUST_LOG: info

# bash's /dev/tcp, so the image needs no HTTP client.
x-health: &health
  interval: 10s
  timeout: 3s
  retries: 3
  start_period: 20s

services:
  # Gives the data volume to the unprivileged user once, then exits.
  data-owner:
    image: cair-rs:latest
    build: .
    user: root
    entrypoint: ["chown", "-R", "${CAIR_UID:-10001}:${CAIR_GID:-10001}", "/var/lib/cair"]
    volumes: ["cair-data:/var/lib/cair"]
    network_mode: none
    restart: "no"

  hub:
    <<: *cair
    command: hub
    # 5005: the 2024 client's port with its shipped `openai = True` (reply, then the rest).
    ports: ["${CAIR_HUB_BIND:-127.0.0.1}:5000:5000", "${CAIR_HUB_BIND:-127.0.0.1}:5005:5005"]
    networks: [internal, public]
    environment:
      <<: *env
      CAIR_HUB_PORT: "5000"
      CAIR_HUB_EXTRA_PORTS: "5005"
      CAIR_HEALTH_PORT: "5000"
      CAIR_ALLOWED_HOSTS: ${CAIR_ALLOWED_HOSTS:-localhost,hub}
      CAIR_DIALOGUE_MANAGER_URL: http://dialogue-manager:5001
      CAIR_PLAN_MANAGER_URL: http://plan-manager:5002
      CAIR_POLICY: ${CAIR_POLICY:-N}
      CAIR_SESSION_LOG_DIR: /var/lib/cair/sessions
    volumes: ["cair-data:/var/lib/cair"]
    healthcheck:
      <<: *health
      test: ["CMD", "bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/5000 && printf 'GET /health HTTP/1.0\\r\\nHost: localhost\\r\\n\\r\\n' >&3 && grep -q '\"ok\"' <&3"]
    depends_on:
      data-owner: { condition: service_completed_successfully }
      dialogue-manager: { condition: service_healthy }
      plan-manager: { condition: service_started }

  dialogue-manager:
    <<: *cair
    command: dialogue-manager
    environment:
      <<: *env
      CAIR_DIALOGUE_MANAGER_PORT: "5001"
      CAIR_HEALTH_PORT: "5001"
      CAIR_ALLOWED_HOSTS: localhost,dialogue-manager
      CAIR_POLICY: ${CAIR_POLICY:-N}
    healthcheck:
      <<: *health
      test: ["CMD", "bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/5001 && printf 'GET /health HTTP/1.0\\r\\nHost: localhost\\r\\n\\r\\n' >&3 && grep -q '\"ok\"' <&3"]

  plan-manager:
    <<: *cair
    command: plan-manager
    environment:
      <<: *env
      CAIR_PLAN_MANAGER_PORT: "5002"
      CAIR_HEALTH_PORT: "5002"
      CAIR_ALLOWED_HOSTS: localhost,plan-manager
    healthcheck:
      <<: *health
      test: ["CMD", "bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/5002 && printf 'GET /health HTTP/1.0\\r\\nHost: localhost\\r\\n\\r\\n' >&3 && grep -q '\"ok\"' <&3"]

  registration:
    <<: *cair
    command: registration
    environment:
      <<: *env
      CAIR_REGISTRATION_PORT: "5003"
      CAIR_HEALTH_PORT: "5003"
      CAIR_ALLOWED_HOSTS: localhost,registration
      CAIR_DATA_DIR: /var/lib/cair
    volumes: ["cair-data:/var/lib/cair"]
    healthcheck:
      <<: *health
      test: ["CMD", "bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/5003 && printf 'GET /health HTTP/1.0\\r\\nHost: localhost\\r\\n\\r\\n' >&3 && grep -q '\"ok\"' <&3"]
    depends_on:
      data-owner: { condition: service_completed_successfully }

  audio-recorder:
    <<: *cair
    command: audio-recorder
    environment:
      <<: *env
      CAIR_AUDIO_RECORDER_PORT: "5004"
      CAIR_HEALTH_PORT: "5004"
      CAIR_ALLOWED_HOSTS: localhost,audio-recorder
      CAIR_REGISTRATION_URL: http://registration:5003
    healthcheck:
      <<: *health
      test: ["CMD", "bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/5004 && printf 'GET /health HTTP/1.0\\r\\nHost: localhost\\r\\n\\r\\n' >&3 && grep -q '\"ok\"' <&3"]
    depends_on:
      registration: { condition: service_healthy }

networks:
  # No published ports and no route out.
  internal:
    internal: true
  public: {}

volumes:
  cair-data:
