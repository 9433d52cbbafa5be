#!/usr/bin/env bash
# The compose integration lane: build the images with podman, run docker-compose.yml with the
# lane override (host networking on 127.0.0.1, pre-built images), run the e2e service, tear
# everything down (also on failure) and print a summary. Exit 0 = passed, 1 = failed,
# 0 with "SKIPPED" when podman cannot be had on this machine.
set -uo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
LANE_DIR=${VPLUS_LANE_DIR:-/var/tmp/vplus-lane}
BASE_TAG=localhost/vplus-base:bookworm
IMAGE=localhost/vplus-bridge:lane
PROJECT=vplus-lane
CA=/etc/ssl/certs/ca-certificates.crt
COMPOSE=${COMPOSE:-podman-compose}
log() { printf '[compose-lane] %s\n' "$*"; }

if ! command -v podman >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    log "installing podman, runc and debootstrap from Debian's packages"
    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq podman runc debootstrap) >/dev/null 2>&1
  fi
fi
if ! command -v podman >/dev/null 2>&1; then
  log "SKIPPED: podman is not available and cannot be installed here"
  exit 0
fi
if ! command -v "$COMPOSE" >/dev/null 2>&1; then
  log "SKIPPED: $COMPOSE not found (pip install podman-compose)"
  exit 0
fi

mkdir -p "$LANE_DIR"
cat > "$LANE_DIR/containers.conf" <<CONF
[containers]
default_ulimits = ["nofile=1024:1024", "nproc=4096:4096"]
[engine]
runtime = "runc"
CONF
export CONTAINERS_CONF="$LANE_DIR/containers.conf"

if ! podman image exists "$BASE_TAG"; then
  MIRROR=$(sed -n 's/^URIs: *\(http[^ ]*debian\)$/\1/p' /etc/apt/sources.list.d/debian.sources 2>/dev/null | head -n 1)
  MIRROR=${MIRROR:-http://deb.debian.org/debian}
  log "building the base image from Debian bookworm ($MIRROR)"
  rm -rf "$LANE_DIR/rootfs"
  if ! debootstrap --variant=minbase --include=python3,python3-venv,python3-pip,ca-certificates bookworm "$LANE_DIR/rootfs" "$MIRROR" >"$LANE_DIR/debootstrap.log" 2>&1; then
    log "FAILED: debootstrap (see $LANE_DIR/debootstrap.log)"
    exit 1
  fi
  tar -C "$LANE_DIR/rootfs" -c . | podman import - "$BASE_TAG" >/dev/null || { log "FAILED: podman import"; exit 1; }
  rm -rf "$LANE_DIR/rootfs"
else
  log "base image $BASE_TAG cached"
fi

log "building $IMAGE"
if ! podman build --network host -v "$CA:$CA:ro" --build-arg "BASE_IMAGE=$BASE_TAG" -t "$IMAGE" . >"$LANE_DIR/build.log" 2>&1; then
  tail -n 30 "$LANE_DIR/build.log"
  log "FAILED: image build (see $LANE_DIR/build.log)"
  exit 1
fi

FILES=(-f docker-compose.yml -f scripts/compose.lane.yml)
cleanup() { "$COMPOSE" -p "$PROJECT" "${FILES[@]}" --profile test down -v >/dev/null 2>&1 || true; }
trap cleanup EXIT
cleanup

log "validating the compose file"
"$COMPOSE" -p "$PROJECT" "${FILES[@]}" --profile test config >"$LANE_DIR/config.yml" 2>"$LANE_DIR/config.err" || {
  cat "$LANE_DIR/config.err"; log "FAILED: compose config"; exit 1; }

log "starting emulator and bridge, then the e2e runner"
"$COMPOSE" -p "$PROJECT" "${FILES[@]}" up -d --no-build emulator bridge >"$LANE_DIR/up.log" 2>&1 || {
  tail -n 30 "$LANE_DIR/up.log"; log "FAILED: compose up"; exit 1; }
"$COMPOSE" -p "$PROJECT" "${FILES[@]}" --profile test run --rm --no-deps e2e 2>&1 | tee "$LANE_DIR/e2e.log"
status=${PIPESTATUS[0]}
summary=$(sed 's/\x1b\[[0-9;]*m//g' "$LANE_DIR/e2e.log" | grep -E '[0-9]+ (passed|failed)' | tail -n 1)
if [ "$status" = 0 ]; then
  log "PASSED: e2e inside the stack: ${summary:-no summary}"
  exit 0
fi
"$COMPOSE" -p "$PROJECT" "${FILES[@]}" logs >"$LANE_DIR/services.log" 2>&1 || true
log "FAILED: e2e exited $status: ${summary:-no summary} (service logs: $LANE_DIR/services.log)"
exit 1
