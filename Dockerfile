# One image with every CAIR-rs binary; docker-compose.yml runs each service from it.
#
# Stages: `chef` (toolchain, system libraries, cargo-chef), `plan` (the dependency recipe: manifests
# and Cargo.lock only), `build` (dependencies compiled from the recipe, a layer Docker reuses until a
# manifest or Cargo.lock changes; then the sources), and the slim runtime, run by an unprivileged user.
FROM rust:1-bookworm AS chef
RUN apt-get update && apt-get install -y --no-install-recommends \
      pkg-config cmake libpocketsphinx-dev libsphinxbase-dev libasound2-dev python3-pip \
    && rm -rf /var/lib/apt/lists/* \
    && cargo install cargo-chef --locked
WORKDIR /src

FROM chef AS plan
COPY . .
RUN cargo chef prepare --recipe-path recipe.json

FROM chef AS build
# The voice encoder weights, fetched apart from the sources so a code change does not fetch them again.
COPY scripts/setup/voice-encoder.sh scripts/setup/whisper.sh scripts/setup/
RUN bash scripts/setup/voice-encoder.sh && bash scripts/setup/whisper.sh
COPY --from=plan /src/recipe.json recipe.json
RUN cargo chef cook --release --recipe-path recipe.json
COPY . .
RUN cargo build --release --locked \
      -p cair -p hub -p dialogue-manager -p plan-manager -p registration -p audio-recorder

FROM debian:bookworm-slim
# SQLite is compiled into the Registration service (rusqlite `bundled`): no libsqlite3 here.
RUN apt-get update && apt-get install -y --no-install-recommends \
      ca-certificates libpocketsphinx3 pocketsphinx-en-us libasound2 \
    && rm -rf /var/lib/apt/lists/* \
    && useradd --system --uid 10001 --home-dir /var/lib/cair --shell /usr/sbin/nologin cair \
    && mkdir -p /var/lib/cair && chown cair:cair /var/lib/cair
COPY --from=build /src/target/release/cair /src/target/release/hub /src/target/release/dialogue-manager \
     /src/target/release/plan-manager /src/target/release/registration /src/target/release/audio-recorder /usr/local/bin/
COPY --from=build /src/models /opt/cair/models
ENV CAIR_HOST=0.0.0.0 CAIR_DATA_DIR=/var/lib/cair CAIR_VOICE_ENCODER=/opt/cair/models/voice-encoder/pretrained.pt \
    CAIR_WHISPER_MODEL=/opt/cair/models/whisper-base \
    CAIR_HEALTH_PORT=5000
USER cair
VOLUME /var/lib/cair
# Alive when the service's `GET /health` answers 200. The port is the container's service port
# (docker-compose.yml sets CAIR_HEALTH_PORT per service); bash's /dev/tcp needs no extra package.
HEALTHCHECK --interval=30s --timeout=5s --start-period=60s --retries=3 \
    CMD ["bash", "-c", "exec 3<>/dev/tcp/127.0.0.1/${CAIR_HEALTH_PORT} && printf 'GET /health HTTP/1.0\\r\\nHost: localhost\\r\\n\\r\\n' >&3 && head -n 1 <&3 | grep -q ' 200 '"]
