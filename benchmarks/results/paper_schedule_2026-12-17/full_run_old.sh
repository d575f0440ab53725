#!/bin/bash
# After run.sh: P-RL on the old code (8c21fee) in the same sitting; sweeps paused again.
cd /work/main
D=runs/bench/paper4
while pgrep -f "paper4/ru[n].sh" >/dev/null; do
  pkill -f "prl_rs.train.*paper4/(lstm_rl|cadrl)-ne[w]"; sleep 3; done
pause() { for g in $(ps -eo pgid,cmd | grep 'prl_rs.sweep run' | grep -v grep | awk '{print $1}'); do kill -$1 -- -$g; done; }
pause STOP
trap 'pause CONT' EXIT
rm -rf $D/prl-old $D/lstm_rl-new $D/cadrl-new
t0=$(date +%s)
(cd /tmp/old && /root/.cache/prl_rs/venv/bin/python -m prl_rs.train --policy prl --config paper --seed 0 --out /work/main/$D/prl-old --resume --no-progress) > $D/prl-old.out 2>&1
echo "prl-old(8c21fee) rc=$? $(( $(date +%s) - t0 )) s end $(date -u +%T) load $(cut -d' ' -f1-3 /proc/loadavg)" >> $D/times.txt
