#!/bin/sh
# Set this machine up to run the generated Compose files with podman, offline:
# podman + podman-compose + runc, a containers.conf that works here, a Debian
# base image built from Debian's packages (no registry needed), the project's
# image on top, credentials, and the two Compose files (plain and secure).
#
#   sudo deploy/setup.sh [SCENARIO]      # default paper-one-obstacle
#   cd deploy && podman-compose -f compose.paper-one-obstacle.yaml up --abort-on-container-exit
#
# Measured on the project's machines (Debian 12, hybrid cgroups, a sandbox):
# crun refuses the hybrid cgroups, runc works; the default rlimits are refused,
# `default_ulimits = []` works.
set -eu
SCENARIO=${1:-paper-one-obstacle}
HERE=$(cd "$(dirname "$0")" && pwd)
REPO=$(dirname "$HERE")
SWARM=${SWARM:-swarm}
BUILD=${BUILD:-/var/tmp/swarm-build}
PYTHON=${PYTHON:-python3}

need() { command -v "$1" >/dev/null 2>&1; }
if ! need podman || ! need podman-compose || ! need runc || ! need debootstrap; then
    apt-get update -q
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q podman podman-compose runc debootstrap
fi

mkdir -p /etc/containers/containers.conf.d
cat > /etc/containers/containers.conf.d/swarm-transport.conf <<'CONF'
[containers]
default_ulimits = []
[engine]
runtime = "runc"
CONF

if ! podman image exists localhost/swarm-base:bookworm; then
    mkdir -p "$BUILD"
    [ -x "$BUILD/rootfs/usr/bin/python3" ] || debootstrap --variant=minbase \
        --include=python3,python3-venv,python3-pip,ca-certificates \
        bookworm "$BUILD/rootfs" http://deb.debian.org/debian
    tar -C "$BUILD/rootfs" -c . | podman import - localhost/swarm-base:bookworm
fi

# The project's wheels and its dependencies', from whatever index this host's pip uses.
"$PYTHON" -m pip wheel -q -w "$HERE/wheels" "$REPO"
"$PYTHON" -m pip download -q -d "$HERE/wheels" "setuptools>=69" wheel  # the build backend
podman build -f "$HERE/Dockerfile" --build-arg BASE=localhost/swarm-base:bookworm \
    --build-arg PIP_OPTS=--no-index -t swarm-transport "$REPO"

rm -rf "$HERE/secure"
"$SWARM" secure "$SCENARIO" --out "$HERE/secure" --cert-dir /run/secrets
chmod 0644 "$HERE"/secure/*.key   # read by the containers' user; the directory stays private
chmod 0700 "$HERE/secure"
"$SWARM" compose "$SCENARIO" -o "$HERE/compose.$SCENARIO.yaml"
"$SWARM" compose "$SCENARIO" --secure -o "$HERE/compose.$SCENARIO.secure.yaml"
mkdir -p "$REPO/runs"
echo "setup.sh: ready; cd $HERE && podman-compose -f compose.$SCENARIO.yaml up --abort-on-container-exit"
