#!/bin/sh
# GetDP counterpart of `stiffact sweep geometries/reference.toml --gaps-um 10 --currents-a 0.1,...,0.6`:
# one mesh (scale $1, default 2), six cold nonlinear solves (GetDP has no continuation here).
# Prints the summed wall and CPU seconds of the six getdp runs (mesh generation excluded).
S=${1:-2}
here=$(dirname "$0")
for I in 0.1 0.2 0.3 0.4 0.5 0.6; do
  python3 "$here/run.py" 10 $I 1 $S --work /tmp/getdp_sweep_$I
done | python3 -c '
import json, sys
rows = [json.loads(l) for l in sys.stdin]
for r in rows: print(r["current_a"], r["force_n"], r["lambda_wb"], r["newton"], r["wall_s"], r["cpu_s"])
print("total wall %.2f s, cpu %.2f s, Newton %d" % (sum(r["wall_s"] for r in rows), sum(r["cpu_s"] for r in rows), sum(r["newton"] for r in rows)))'
