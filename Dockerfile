# One image with every CAIR-rs binary; docker-compose.yml runs each service from it.
FROM rust:1-bookworm AS build
RUN apt-get update && apt-get install -y --no-install-recommends \
      pkg-config libssl-dev libsqlite3-dev libpocketsphinx-dev libsphinxbase-dev libasound2-dev python3-pip \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
RUN bash scripts/setup/voice-encoder.sh && cargo build --release --locked \
      -p cair -p hub -p dialogue-manager -p plan-manager -p registration -p audio-recorder

FROM debian:bookworm-slim
RUN apt-get update && apt-get install -y --no-install-recommends \
      ca-certificates libssl3 libsqlite3-0 libpocketsphinx3 pocketsphinx-en-us libasound2 \
    && rm -rf /var/lib/apt/lists/*
COPY --from=build /src/target/release/cair /src/target/release/hub /src/target/release/dialogue-manager \
     /src/target/release/plan-manager /src/target/release/registration /src/target/release/audio-recorder /usr/local/bin/
COPY --from=build /src/models /opt/cair/models
ENV CAIR_HOST=0.0.0.0 CAIR_DATA_DIR=/var/lib/cair CAIR_VOICE_ENCODER=/opt/cair/models/voice-encoder/pretrained.pt
VOLUME /var/lib/cair
