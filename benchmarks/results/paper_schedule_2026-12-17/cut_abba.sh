#!/bin/bash
# After run2.sh: the cut-down paper schedule (200 IL episodes x 5 epochs + 320 RL
# episodes), P-RL, old (8c21fee) and new code in ABBA order, to separate code from drift.
cd /work/main
D=runs/bench/paper4
while pgrep -f "paper4/run[2].sh" >/dev/null; do sleep 3; done
pause() { for g in $(ps -eo pgid,cmd | grep 'prl_rs.sweep run' | grep -v grep | awk '{print $1}'); do kill -$1 -- -$g; done; }
pause STOP
trap 'pause CONT' EXIT
cutrun() { # label python cwd
  rm -rf $D/cut-$1
  local t0=$(date +%s.%N)
  (cd $3 && $2 -m prl_rs.train --policy prl --config paper --seed 0 --out /work/main/$D/cut-$1 --no-progress \
     --set il.episodes=200 --set il.epochs=5 --set rl.episodes=320) > $D/cut-$1.out 2>&1
  echo "cut-$1 rc=$? $(echo "$(date +%s.%N) - $t0" | bc) s end $(date -u +%T) load $(cut -d' ' -f1-3 /proc/loadavg)" >> $D/times.txt
}
cutrun old1 /root/.cache/prl_rs/venv/bin/python /tmp/old
cutrun new1 /work/main/.venv/bin/python /work/main
cutrun new2 /work/main/.venv/bin/python /work/main
cutrun old2 /root/.cache/prl_rs/venv/bin/python /tmp/old
