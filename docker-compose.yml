# Each CAIR-rs service in its own container, wired by the services' environment
# variables. `cair serve` runs the same services in one process without any of this.
#   docker compose up --build        # the robot clients call port 5000
x-cair: &cair
  build: .
  image: cair-rs:latest
  restart: unless-stopped
  environment: &env
    CAIR_HOST: 0.0.0.0
    RUST_LOG: info

services:
  hub:
    <<: *cair
    command: hub
    ports: ["5000:5000"]
    environment:
      <<: *env
      CAIR_HUB_PORT: "5000"
      CAIR_HEALTH_PORT: "5000"
      CAIR_DIALOGUE_MANAGER_URL: http://dialogue-manager:5001
      CAIR_PLAN_MANAGER_URL: http://plan-manager:5002
      CAIR_POLICY: ${CAIR_POLICY:-N}
      CAIR_SESSION_LOG_DIR: /var/lib/cair/sessions
    volumes: ["cair-data:/var/lib/cair"]
    depends_on: [dialogue-manager, plan-manager]

  dialogue-manager:
    <<: *cair
    command: dialogue-manager
    environment:
      <<: *env
      CAIR_DIALOGUE_MANAGER_PORT: "5001"
      CAIR_HEALTH_PORT: "5001"
      CAIR_POLICY: ${CAIR_POLICY:-N}

  plan-manager:
    <<: *cair
    command: plan-manager
    environment:
      <<: *env
      CAIR_PLAN_MANAGER_PORT: "5002"
      CAIR_HEALTH_PORT: "5002"

  registration:
    <<: *cair
    command: registration
    ports: ["5003:5003"]
    environment:
      <<: *env
      CAIR_REGISTRATION_PORT: "5003"
      CAIR_HEALTH_PORT: "5003"
      CAIR_DATA_DIR: /var/lib/cair
    volumes: ["cair-data:/var/lib/cair"]

  audio-recorder:
    <<: *cair
    command: audio-recorder
    ports: ["5004:5004"]
    environment:
      <<: *env
      CAIR_AUDIO_RECORDER_PORT: "5004"
      CAIR_HEALTH_PORT: "5004"
      CAIR_REGISTRATION_URL: http://registration:5003
    depends_on: [registration]

volumes:
  cair-data:
