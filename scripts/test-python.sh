#!/usr/bin/env bash
# Build the Python package into a virtual environment and run its tests (python/tests).
#   scripts/test-python.sh [pytest args]
# The environment lives in target/python-venv (re-used between runs); the wheel is built by
# maturin from python/ with the workspace's release profile, so the Rust dependencies already
# built by `cargo build --release` are re-used.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
venv="${STALLFLUTTER_VENV:-$root/target/python-venv}"
python="${PYTHON:-python3}"

if [ ! -x "$venv/bin/python" ]; then
    "$python" -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --upgrade "pip>=23"
"$venv/bin/python" -m pip install --quiet "$root/python[study,plot,xarray]" pytest==9.2.0
# The CLI binary the tests compare against (same sources, release build). Built by the same
# invocation as the Rust tests', so that after `cargo test --release --workspace` it is already
# up to date (`cargo build -p stallflutter-cli` resolves fewer features, without the
# dev-dependencies', and would build the library a second time).
cargo test --release --workspace --no-run --quiet --manifest-path "$root/Cargo.toml"
export STALLFLUTTER_BIN="$root/target/release/stallflutter"
cd "$root"
# Headless plots (the tests draw with matplotlib and read the drawn data back).
export MPLBACKEND=Agg
exec "$venv/bin/pytest" -q python/tests "$@"
