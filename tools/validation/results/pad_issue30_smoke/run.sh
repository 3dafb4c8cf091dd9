#!/bin/bash
# smoke pad study, issue 30 stretch-limited pad (knee 0.9, stretch 0.65), on the firm beds of /tmp/m31e
# usage: run.sh SEED PAD...
s=$1; shift
for pad in "$@"; do
  [ -s s${s}_$pad.sum.json ] && continue
  echo "{\"preset\": \"smoke\", \"seed\": $s, \"pad\": \"$pad\"}" > s${s}_$pad.json
  ./boxdem run s${s}_$pad.json -o s${s}_$pad.h5 --threads 1 --pad-cache none --sample /tmp/m31e/s$s.h5.ckpt.bed.h5 > s${s}_$pad.sum.json 2> s${s}_$pad.err
done
