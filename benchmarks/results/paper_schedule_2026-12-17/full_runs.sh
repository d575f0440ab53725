#!/bin/bash
# Paper schedule, seed 0, 2 threads, idle machine: new code (main HEAD) for all four
# methods and the code before the fast path (8c21fee, /tmp/old) for P-RL.
# The belief sweeps are paused (SIGSTOP) for the duration and resumed after.
cd /work/main
D=runs/bench/paper4
NEW=/work/main/.venv/bin/python
OLD=/root/.cache/prl_rs/venv/bin/python
pause() { for g in $(ps -eo pgid,cmd | grep 'prl_rs.sweep run' | grep -v grep | awk '{print $1}'); do kill -$1 -- -$g; done; }
pause STOP
trap 'pause CONT' EXIT
echo "start $(date -u +%T) load $(cut -d' ' -f1-3 /proc/loadavg)" >> $D/times.txt
one() { # label python cwd policy
  local t0=$(date +%s)
  (cd $3 && $2 -m prl_rs.train --policy $4 --config paper --seed 0 --out /work/main/$D/$1 --resume --no-progress) > $D/$1.out 2>&1
  echo "$1 rc=$? $(( $(date +%s) - t0 )) s end $(date -u +%T) load $(cut -d' ' -f1-3 /proc/loadavg)" >> $D/times.txt
}
one prl-new $NEW /work/main prl
one prl-old $OLD /tmp/old prl
one sarl-new $NEW /work/main sarl
one lstm_rl-new $NEW /work/main lstm_rl
one cadrl-new $NEW /work/main cadrl
echo "done $(date -u +%T)" >> $D/times.txt
