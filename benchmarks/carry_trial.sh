#!/usr/bin/env bash
# Carry one unfinished sweep trial from one machine to the next through git.
#
# runs/ is not committed, and the machines these sessions run on are replaced
# between (and sometimes within) sessions, so a training longer than a session
# would restart from nothing every time. This packs the trial's directory (its
# checkpoint.pt holds the replay memory: ~66 MB raw, ~7 MB with zstd's long
# window, which finds the frames that consecutive entries share) and the
# sweep's manifest into carry/, to be committed; `restore` unpacks it into
# runs/, after which `python -m prl_rs.sweep run ... --only TRIAL` resumes the
# trial from its checkpoint. Delete the archive once the trial is exported.
#
#   benchmarks/carry_trial.sh save    SWEEP TRIAL   # runs/ -> carry/
#   benchmarks/carry_trial.sh restore SWEEP TRIAL   # carry/ -> runs/
set -euo pipefail

if [[ $# -ne 3 || ( $1 != save && $1 != restore ) ]]; then
    echo "usage: $0 save|restore SWEEP TRIAL" >&2
    exit 2
fi
action=$1 sweep=sweep-$2 trial=$3
archive="carry/$sweep--$trial.tar.zst"

case $action in
save)
    src="runs/$sweep/trials/$trial"
    [[ -f $src/checkpoint.pt ]] || { echo "no checkpoint in $src" >&2; exit 1; }
    # Copy first: the trainer rewrites checkpoint.pt (atomically) and appends to
    # log.csv while this runs; a resume truncates log.csv to the checkpoint's rows.
    stage=$(mktemp -d)
    trap 'rm -rf "$stage"' EXIT
    mkdir -p "$stage/$sweep/trials"
    cp runs/"$sweep"/sweep.json runs/"$sweep"/sweep.toml "$stage/$sweep/"
    cp -a "$src" "$stage/$sweep/trials/"
    mkdir -p carry
    tar -C "$stage" -cf - "$sweep" | zstd -q -19 --long=27 -T1 -o "$archive.tmp" -f
    mv "$archive.tmp" "$archive"
    ls -l "$archive"
    ;;
restore)
    [[ -f $archive ]] || { echo "no archive $archive" >&2; exit 1; }
    [[ ! -e runs/$sweep/trials/$trial ]] || { echo "runs/$sweep/trials/$trial exists; not overwriting" >&2; exit 1; }
    mkdir -p runs
    if [[ -e runs/$sweep/sweep.json ]]; then
        # Keep this machine's manifest; add only the trial.
        zstd -q -d --long=27 -c "$archive" | tar -C runs -xf - "$sweep/trials/$trial"
    else
        zstd -q -d --long=27 -c "$archive" | tar -C runs -xf -
    fi
    echo "restored runs/$sweep/trials/$trial"
    ;;
esac
