#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# One chunk of a long `ness train` run: resumes runs/<NAME> from its checkpoint (or from the one
# kept in models/training/in-progress/<NAME>/ when the run folder is missing, as on a fresh
# machine), trains for at most SECONDS of wall time (then SIGINT: the loop writes its checkpoint
# and exits 130), and copies the checkpoint and the log back to
# models/training/in-progress/<NAME>/, the one place a run in progress lives in the repository
# (see docs/training.md, "Long runs"). The training options are read from
# models/training/in-progress/<NAME>/args (one line, the `ness train` options after --output),
# so every chunk runs the same trajectory. When the run has finished, the checkpoint is removed
# from in-progress/ and the final weights are left in runs/<NAME>/.
# Usage: scripts/train_chunk.sh NAME SECONDS [--ness BIN]
set -euo pipefail
cd "$(dirname "$0")/.."
[[ $# -ge 2 ]] || { echo "usage: scripts/train_chunk.sh NAME SECONDS [--ness BIN]" >&2; exit 2; }
name=$1
seconds=$2
ness=build/bin/ness
[[ "${3:-}" == "--ness" ]] && ness=$4
keep=models/training/in-progress/$name
run=runs/$name
[[ -f $keep/args ]] || { echo "train_chunk.sh: $keep/args (the run's options) missing" >&2; exit 2; }
read -r -a args < "$keep/args"
mkdir -p "$run"
if [[ ! -f $run/checkpoint.safetensors && -f $keep/checkpoint.safetensors ]]; then
  cp "$keep/checkpoint.safetensors" "$run/checkpoint.safetensors"
  [[ -f $keep/log.jsonl ]] && cp "$keep/log.jsonl" "$run/log.jsonl"
fi
resume=()
[[ -f $run/checkpoint.safetensors ]] && resume=(--resume)
rc=0
timeout -s INT "$seconds" "$ness" train --output "$run" "${args[@]}" "${resume[@]}" || rc=$?
if [[ $rc -eq 0 ]]; then
  echo "train_chunk.sh: run $name finished; final weights in $run/"
  rm -f "$keep/checkpoint.safetensors"
  cp "$run/log.jsonl" "$keep/log.jsonl"
  exit 0
fi
# 124 (timeout's SIGINT) or 130 (the loop's own exit on SIGINT): a chunk ended, not the run.
[[ $rc -eq 124 || $rc -eq 130 ]] || { echo "train_chunk.sh: ness train failed (rc $rc)" >&2; exit "$rc"; }
cp "$run/checkpoint.safetensors" "$keep/checkpoint.safetensors.tmp"
mv "$keep/checkpoint.safetensors.tmp" "$keep/checkpoint.safetensors"
cp "$run/log.jsonl" "$keep/log.jsonl"
echo "train_chunk.sh: chunk done; checkpoint kept in $keep/ (commit it to continue elsewhere)"
