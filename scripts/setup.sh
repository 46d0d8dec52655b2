#!/usr/bin/env bash
# Installs everything the workspace needs beyond the stock Rust image, into ignored folders:
#   .venv/            Python venv: torch (libtorch for tch), mujoco (libmujoco), notebook tools
#   .deps/libtorch    link to the venv's torch package (include/ + lib/), read by torch-sys
#   .deps/mujoco/     libmujoco.so.3.17.0 and its libmujoco.so link, read by mujoco-rs
#   .deps/assets/     agent models from the gymnasium and gymnasium-robotics wheels
# .cargo/config.toml points cargo at these paths, so a plain `cargo build` works afterwards.
#
# Idempotent: each step leaves a stamp naming what it installed and is skipped when the stamp
# matches. GPU=1 installs the full CUDA build of torch instead of the lean CPU set.
set -euo pipefail

cd "$(dirname "$0")/.."
ROOT=$(pwd)
VENV="$ROOT/.venv"
DEPS="$ROOT/.deps"
GPU=${GPU:-0}
PYTHON=${PYTHON:-python3}

TORCH_VERSION=2.11.0
# The two CUDA-13 runtime wheels libtorch_cpu.so needs (pins from torch 2.11.0's cuda-toolkit 13.0.2).
CUDA_RUNTIME=nvidia-cuda-runtime==13.0.96
CUDA_CUPTI=nvidia-cuda-cupti==13.0.85
MUJOCO_VERSION=3.17.0
GYMNASIUM=gymnasium==1.4.0
GYMNASIUM_ROBOTICS=gymnasium-robotics==1.4.2
NOTEBOOK_PACKAGES=(polars==2.1.0 pyarrow==26.0.1 matplotlib==3.11.2 nbclient==0.11.0 nbformat==5.11.1 ipykernel==7.4.0)

step() { printf '\033[1msetup:\033[0m %s\n' "$*" >&2; }
fail() {
  printf 'setup: FAILED: %s\n' "$1" >&2
  [ $# -gt 1 ] && printf '  fix: %s\n' "$2" >&2
  exit 1
}
# stamp NAME VALUE: true when .deps/stamps/NAME already holds VALUE.
stamped() { [ -f "$DEPS/stamps/$1" ] && [ "$(cat "$DEPS/stamps/$1")" = "$2" ]; }
stamp() { mkdir -p "$DEPS/stamps"; printf '%s' "$2" >"$DEPS/stamps/$1"; }

mkdir -p "$DEPS"

# 1. Python venv -------------------------------------------------------------------------
command -v "$PYTHON" >/dev/null || fail "no $PYTHON on PATH" "install Python 3.10+ (apt-get install python3 python3-venv)"
if [ ! -x "$VENV/bin/python" ]; then
  step "creating the Python venv in .venv"
  "$PYTHON" -m venv "$VENV" || fail "python3 -m venv failed" "apt-get install python3-venv, then rerun make setup"
fi
PIP=("$VENV/bin/python" -m pip install --disable-pip-version-check --no-warn-conflicts -q)

# 2. torch (libtorch for tch) ------------------------------------------------------------
torch_key="torch=$TORCH_VERSION gpu=$GPU"
if ! stamped torch "$torch_key"; then
  if [ "$GPU" = 1 ]; then
    step "installing torch==$TORCH_VERSION with its CUDA libraries (about 2.7 GB)"
    "${PIP[@]}" "torch==$TORCH_VERSION" || fail "pip install torch==$TORCH_VERSION failed" "check that PyPI is reachable, then rerun GPU=1 make setup"
  else
    step "installing torch==$TORCH_VERSION, lean CPU set (about 540 MB)"
    "${PIP[@]}" --no-deps "torch==$TORCH_VERSION" "$CUDA_RUNTIME" "$CUDA_CUPTI" \
      || fail "pip install of torch==$TORCH_VERSION (lean) failed" "check that PyPI is reachable, then rerun make setup"
  fi
  stamp torch "$torch_key"
fi
TORCH_DIR=$("$VENV/bin/python" - <<'PY'
import importlib.util, pathlib
spec = importlib.util.find_spec("torch")
print(pathlib.Path(spec.origin).parent if spec else "")
PY
)
[ -f "$TORCH_DIR/lib/libtorch_cpu.so" ] || fail "torch in .venv has no lib/libtorch_cpu.so" "rm -rf .venv .deps/stamps and rerun make setup"
# Only when it changes: a new link's mtime would make torch-sys rebuild on every setup.
[ "$(readlink "$DEPS/libtorch")" = "$TORCH_DIR" ] || ln -sfn "$TORCH_DIR" "$DEPS/libtorch"

# 3. libmujoco from the mujoco wheel -------------------------------------------------------
if ! stamped mujoco "$MUJOCO_VERSION"; then
  step "installing mujoco==$MUJOCO_VERSION"
  "${PIP[@]}" "mujoco==$MUJOCO_VERSION" || fail "pip install mujoco==$MUJOCO_VERSION failed" "check that PyPI is reachable"
  stamp mujoco "$MUJOCO_VERSION"
fi
MUJOCO_PKG=$("$VENV/bin/python" -c 'import importlib.util, pathlib; print(pathlib.Path(importlib.util.find_spec("mujoco").origin).parent)')
MUJOCO_LIB="$MUJOCO_PKG/libmujoco.so.$MUJOCO_VERSION"
[ -f "$MUJOCO_LIB" ] || fail "the mujoco wheel has no libmujoco.so.$MUJOCO_VERSION" "rm -rf .venv .deps/stamps and rerun make setup"
mkdir -p "$DEPS/mujoco"
# Replace the library only when it differs, and by rename: writing over a library that running
# binaries have mapped (a training run, say) kills them with SIGSEGV.
if ! cmp -s "$MUJOCO_LIB" "$DEPS/mujoco/libmujoco.so.$MUJOCO_VERSION"; then
  cp "$MUJOCO_LIB" "$DEPS/mujoco/.libmujoco.so.tmp"
  mv -f "$DEPS/mujoco/.libmujoco.so.tmp" "$DEPS/mujoco/libmujoco.so.$MUJOCO_VERSION"
fi
[ "$(readlink "$DEPS/mujoco/libmujoco.so")" = "libmujoco.so.$MUJOCO_VERSION" ] \
  || ln -sfn "libmujoco.so.$MUJOCO_VERSION" "$DEPS/mujoco/libmujoco.so"

# 4. Agent assets (never committed) ------------------------------------------------------
assets_key="$GYMNASIUM $GYMNASIUM_ROBOTICS"
if ! stamped assets "$assets_key" || [ ! -f "$DEPS/assets/gymnasium/envs/mujoco/assets/ant.xml" ]; then
  step "unpacking agent assets from $GYMNASIUM and $GYMNASIUM_ROBOTICS"
  wheels=$(mktemp -d)
  trap 'rm -rf "$wheels"' EXIT
  "$VENV/bin/python" -m pip download --disable-pip-version-check -q --no-deps -d "$wheels" "$GYMNASIUM" "$GYMNASIUM_ROBOTICS" \
    || fail "pip download of the gymnasium wheels failed" "check that PyPI is reachable"
  rm -rf "$DEPS/assets"
  mkdir -p "$DEPS/assets"
  "$VENV/bin/python" - "$wheels" "$DEPS/assets" <<'PY'
import pathlib, sys, zipfile
src, dst = map(pathlib.Path, sys.argv[1:])
wanted = ("gymnasium/envs/mujoco/assets/", "gymnasium_robotics/envs/assets/")
count = 0
for wheel in src.glob("*.whl"):
    with zipfile.ZipFile(wheel) as z:
        for name in z.namelist():
            if name.startswith(wanted) and not name.endswith("/"):
                z.extract(name, dst)
                count += 1
if count == 0:
    sys.exit("no asset files found in the downloaded wheels")
print(f"setup: unpacked {count} asset files", file=sys.stderr)
PY
  [ -f "$DEPS/assets/gymnasium/envs/mujoco/assets/ant.xml" ] || fail "ant.xml missing after unpacking" "rm -rf .deps/assets and rerun make setup"
  stamp assets "$assets_key"
fi

# 5. Notebook tools ----------------------------------------------------------------------
nb_key="${NOTEBOOK_PACKAGES[*]}"
if ! stamped notebooks "$nb_key"; then
  step "installing notebook tools: ${NOTEBOOK_PACKAGES[*]}"
  "${PIP[@]}" "${NOTEBOOK_PACKAGES[@]}" || fail "pip install of the notebook tools failed" "check that PyPI is reachable"
  stamp notebooks "$nb_key"
fi

# 6. Slurm, for the Slurm engine's test (optional) -----------------------------------------
# Debian's slurm-wlm and munge; the test (scripts/test-slurm.sh) runs a private cluster with
# them. Where they cannot be installed the test says SKIPPED and why; nothing else needs them.
slurm_tools="sbatch squeue scontrol slurmctld slurmd munged"
slurm_missing() { for t in $slurm_tools; do command -v "$t" >/dev/null || return 0; done; return 1; }
if slurm_missing && [ "${SLURM_SETUP:-1}" = 1 ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    step "installing Debian's slurm-wlm and munge (for the Slurm engine's test)"
    export DEBIAN_FRONTEND=noninteractive
    apt-get install -y -q slurm-wlm munge >/dev/null 2>&1 \
      || { apt-get update -q >/dev/null 2>&1 && apt-get install -y -q slurm-wlm munge >/dev/null 2>&1; } \
      || step "could not install slurm-wlm and munge; the Slurm test will be skipped"
  else
    step "slurm-wlm and munge are not installed and this user cannot apt-get them; the Slurm test will be skipped"
  fi
fi

step "ready (torch $TORCH_VERSION$([ "$GPU" = 1 ] && echo ' CUDA'), mujoco $MUJOCO_VERSION, assets in .deps/assets)"
