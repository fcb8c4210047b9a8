#!/usr/bin/env bash
# What the plan-manager crate needs on a fresh machine: only its tests do, because their
# HTTP client (reqwest with native-tls) links OpenSSL. Idempotent.
set -euo pipefail

need=()
command -v pkg-config >/dev/null 2>&1 || need+=(pkg-config)
dpkg -s libssl-dev >/dev/null 2>&1 || need+=(libssl-dev)
if ((${#need[@]})); then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}"
fi
