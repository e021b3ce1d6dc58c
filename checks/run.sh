#!/usr/bin/env bash
# Python cross-checks: create checks/.venv from checks/requirements.txt if missing, then pytest.
#   bash checks/run.sh                 # all checks (CLI / equations.json ones skip if missing)
#   bash checks/run.sh --require       # ... and fail if the Rust CLI or equations.json is missing
#   bash checks/run.sh -k fixture -x   # other arguments go to pytest
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
venv="$here/.venv"
stamp="$venv/.requirements.sha"
want="$(sha256sum "$here/requirements.txt" | cut -d' ' -f1)"
if [[ ! -x "$venv/bin/python" || ! -f "$stamp" || "$(cat "$stamp")" != "$want" ]]; then
    echo "checks/run.sh: creating $venv from requirements.txt" >&2
    start=$SECONDS
    python3 -m venv "$venv"
    "$venv/bin/pip" install -q --disable-pip-version-check -r "$here/requirements.txt"
    echo "$want" > "$stamp"
    echo "checks/run.sh: venv ready in $((SECONDS - start)) s" >&2
fi
args=()
for a in "$@"; do
    if [[ "$a" == "--require" ]]; then export ENBEAM_CHECKS_REQUIRE=1; else args+=("$a"); fi
done
# XLA compilation cache outside the clone (a speed-up when the machine is reused; harmless when not)
export ENBEAM_JAX_CACHE="${ENBEAM_JAX_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/enbeam-checks-jax}"
cd "$here/.."
exec "$venv/bin/python" -m pytest -q "$here" ${args[@]+"${args[@]}"}
