#!/usr/bin/env bash
# What the HTTP clients need on a fresh machine: reqwest uses rustls with the aws-lc-rs
# crypto provider, whose C sources are built with a C compiler and CMake. Idempotent.
set -euo pipefail

need=()
command -v cmake >/dev/null 2>&1 || need+=(cmake)
command -v cc >/dev/null 2>&1 || need+=(build-essential)
if ((${#need[@]})); then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}"
fi
