#!/bin/bash
# Full-size imitation data (2000 episodes), 3 epochs + 1 RL round: old vs new, ABBA.
cd /work/main
D=runs/bench/paper4
pause() { for g in $(ps -eo pgid,cmd | grep 'prl_rs.sweep run' | grep -v grep | awk '{print $1}'); do kill -$1 -- -$g; done; }
pause STOP
trap 'pause CONT' EXIT
ilrun() { # label python cwd
  rm -rf $D/il-$1
  (cd $3 && $2 -m prl_rs.train --policy prl --config paper --seed 0 --out /work/main/$D/il-$1 --no-progress \
     --set il.epochs=3 --set rl.episodes=32) > $D/il-$1.out 2>&1
  echo "il-$1 rc=$? IL $(awk -F, '$1=="il_train"{printf "%s ", $15}' $D/il-$1/log.csv) RL $(awk -F, '$1=="rl"{printf "%s %s", $14, $15}' $D/il-$1/log.csv) end $(date -u +%T)" >> $D/times.txt
}
ilrun old1 /root/.cache/prl_rs/venv/bin/python /tmp/old
ilrun new1 /work/main/.venv/bin/python /work/main
ilrun new2 /work/main/.venv/bin/python /work/main
ilrun old2 /root/.cache/prl_rs/venv/bin/python /tmp/old
