#!/usr/bin/env bash
# Setup for the study crate: the font its PNG figures are drawn with.
# plotters (ab_glyph) has no system font lookup; crates/study/src/figures.rs loads DejaVu Sans
# from Debian's fonts-dejavu-core at its standard path (or the file named by CAIR_FONT).
# Idempotent: installs nothing when the font is already there.
set -euo pipefail

FONT=/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf

if [[ -n "${CAIR_FONT:-}" ]]; then
    if [[ -r "$CAIR_FONT" ]]; then
        echo "study: using CAIR_FONT=$CAIR_FONT"
        exit 0
    fi
    echo "study: CAIR_FONT=$CAIR_FONT is not readable" >&2
    exit 1
fi

if [[ -r "$FONT" ]]; then
    echo "study: $FONT present"
    exit 0
fi

if [[ $(id -u) -ne 0 ]]; then
    SUDO=sudo
else
    SUDO=
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends fonts-dejavu-core

if [[ ! -r "$FONT" ]]; then
    echo "study: fonts-dejavu-core installed but $FONT is missing" >&2
    exit 1
fi
echo "study: installed $FONT"
