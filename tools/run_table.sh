#!/usr/bin/env bash
# Reproduces a table of the paper: runs `rgbds_slam run` on every sequence of a list and gathers
# their metrics.json into one Markdown table (`rgbds_slam table`).
#
# Usage: tools/run_table.sh LIST OUT_DIR [extra run options...]
#   LIST     lines "NAME CONFIG DATASET_DIR [run options...]" ('#' starts a comment; relative paths
#            are taken from the repository root), e.g. tools/sequences/replica.txt
#   OUT_DIR  one run folder per NAME, plus table.md
# Extra options go to every run (e.g. --max-frames 100). A sequence whose dataset folder is
# missing is skipped with a message; a failed run stops the script (its run.log says why).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
binary=${RGBDS_BINARY:-$root/build/rgbds_slam}
if [ $# -lt 2 ]; then
  sed -n '2,11p' "$0" >&2
  exit 2
fi
list=$1
out=$2
shift 2
[ -f "$list" ] || { echo "run_table.sh: sequence list $list does not exist" >&2; exit 2; }
[ -x "$binary" ] || { echo "run_table.sh: $binary is missing; build first (tools/build.sh)" >&2; exit 2; }
mkdir -p "$out"
runs=()
while read -r name config dataset options; do
  [[ -z "${name:-}" || "$name" == \#* ]] && continue
  [[ "$config" = /* ]] || config=$root/$config
  [[ "$dataset" = /* ]] || dataset=$root/$dataset
  if [ ! -d "$dataset" ]; then
    echo "run_table.sh: $name: dataset folder $dataset not found, skipped" >&2
    continue
  fi
  echo "run_table.sh: $name" >&2
  # shellcheck disable=SC2086 # the list's options are words
  "$binary" run --config "$config" --dataset "$dataset" --out "$out/$name" $options "$@"
  runs+=("$out/$name")
done <"$list"
if [ ${#runs[@]} -eq 0 ]; then
  echo "run_table.sh: no sequence of $list was found" >&2
  exit 1
fi
"$binary" table "${runs[@]}" --out "$out/table.md"
cat "$out/table.md"
