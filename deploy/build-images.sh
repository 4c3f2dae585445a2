#!/usr/bin/env bash
# Builds the container images windfarm-actor:TAG and windfarm-learner:TAG (TAG: $WINDFARM_IMAGE_TAG,
# default `latest`) from prebuilt release binaries, and the deployment secrets (deploy/secrets/:
# CA, learner certificate, token; see make-secrets.sh) if they are not there yet.
#
#   bash deploy/build-images.sh              # then: docker compose -f deploy/compose.yaml up
#   WINDFARM_TORCH=cuda bash deploy/build-images.sh   # learner with the CUDA libtorch (tag cuda)
#
# Binaries: target/release/{actor,learner}, built first with `cargo build --release --bins` when
# missing (scripts/bootstrap.sh provides libtorch). The learner image gets the libtorch libraries
# the binary links, found with ldd.
#
# Base image: the Dockerfiles name debian:bookworm-slim. If the Engine does not have it, it is
# pulled; where no registry answers (an offline machine), a minimal Debian bookworm is made with
# debootstrap (from the Debian mirror, $WINDFARM_DEBIAN_MIRROR) and imported under that tag, once:
# later builds reuse it. debootstrap is installed with apt-get when missing (needs root).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
tag="${WINDFARM_IMAGE_TAG:-latest}"
flavour="${WINDFARM_TORCH:-cpu}"
base="debian:bookworm-slim"
mirror="${WINDFARM_DEBIAN_MIRROR:-http://deb.debian.org/debian}"
log() { echo "build-images: $*" >&2; }

# 1. The binaries.
if [ ! -x target/release/actor ] || [ ! -x target/release/learner ]; then
  log "building the release binaries"
  # shellcheck source-path=SCRIPTDIR/.. source=scripts/bootstrap.sh
  . "$root/scripts/bootstrap.sh"
  cargo build --release --bins -p actor -p learner
fi

# 2. The base image.
make_base() {
  if ! command -v debootstrap >/dev/null; then
    log "installing debootstrap"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q debootstrap >/dev/null
  fi
  local rootfs
  rootfs="$(mktemp -d /tmp/windfarm-rootfs.XXXXXX)"
  trap 'rm -rf "$rootfs"' RETURN
  log "debootstrap --variant=minbase bookworm from $mirror (once; takes a few minutes)"
  debootstrap --variant=minbase bookworm "$rootfs" "$mirror" >/dev/null
  rm -rf "$rootfs"/var/lib/apt/lists/* "$rootfs"/var/cache/apt/*.bin "$rootfs"/usr/share/doc \
    "$rootfs"/usr/share/man "$rootfs"/usr/share/locale
  tar -C "$rootfs" -c . | docker import \
    --change 'ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin' \
    --change 'CMD ["bash"]' - "$base" >/dev/null
  log "imported a debootstrap bookworm as $base"
}
if ! docker image inspect "$base" >/dev/null 2>&1; then
  if ! timeout 60 docker pull -q "$base" >/dev/null 2>&1; then
    make_base
  fi
fi

# 3. The build context: binaries and libraries, hard-linked where possible (no 0.5 GB copy).
context="$root/target/docker-context"
rm -rf "$context"
mkdir -p "$context/bin" "$context/lib"
link() { ln -f "$1" "$2" 2>/dev/null || cp -f "$1" "$2"; }
link target/release/actor "$context/bin/actor"
link target/release/learner "$context/bin/learner"
# Every library the learner links that the base image lacks: those outside the system folders.
ldd target/release/learner | awk '/=> \// {print $3}' | while read -r lib; do
  case "$lib" in
    /lib/*|/usr/lib/*|/lib64/*) ;;
    *) link "$(readlink -f "$lib")" "$context/lib/$(basename "$lib")" ;;
  esac
done
if [ "$flavour" = cuda ]; then
  # libtorch_cuda opens more NVIDIA libraries at run time than ldd shows: take them all.
  site="$(dirname "$(dirname "$(ldd target/release/learner | awk '/libtorch_cpu/ {print $3}')")")"
  for dir in "$site"/lib "$site"/../nvidia/*/lib; do
    [ -d "$dir" ] || continue
    find "$dir" -maxdepth 1 -name '*.so*' | while read -r lib; do
      link "$(readlink -f "$lib")" "$context/lib/$(basename "$lib")"
    done
  done
  tag="${WINDFARM_IMAGE_TAG:-cuda}"
fi
[ -f "$context/lib/libtorch_cpu.so" ] || { log "libtorch_cpu.so not found by ldd target/release/learner"; exit 1; }

# 4. The images.
build() {
  # The legacy builder's deprecation notice and the steps go to a log shown only on failure.
  docker build -q -f "deploy/docker/$1.Dockerfile" -t "windfarm-$1:$tag" "$context" \
    >"$context/$1.build.log" 2>&1 || { cat "$context/$1.build.log" >&2; exit 1; }
}
build actor
build learner
log "built windfarm-actor:$tag ($(docker image inspect -f '{{.Size}}' "windfarm-actor:$tag" | awk '{printf "%.0f MB", $1/1e6}')) and windfarm-learner:$tag ($(docker image inspect -f '{{.Size}}' "windfarm-learner:$tag" | awk '{printf "%.0f MB", $1/1e6}'))"

# 5. The secrets compose mounts (kept if present).
bash deploy/make-secrets.sh >/dev/null
