#!/usr/bin/env python3
"""Fig. 4 of Silbert, Grest & Landry (2002): P(f_n) at small forces across mu, from a friction
study (client/examples/friction-study.json). Prints one column of P per mu, writes the study's
plot of the same curves to fig4.svg.   python3 client/examples/fig4.py [URL] STUDY_ID"""
import os, sys
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))
import granular

study = granular.Client(sys.argv[1] if len(sys.argv) > 2 else None).study(sys.argv[-1])
groups = sorted(study.results()["groups"], key=lambda g: g["params"].get("mu", 0))
curves = {g["params"].get("mu"): g["statistics"]["pfn"] for g in groups if g["statistics"]}
f = next(iter(curves.values()))["f"]  # the bins (the same for every group)
f = f["mean"] if isinstance(f, dict) else f
print("# f_n/<f_n>\t" + "\t".join(f"P(mu={mu})" for mu in curves))
for k, fk in enumerate(f):
    if fk <= 1.0:  # the small-force end, where mu changes the distribution
        print(f"{fk:.3g}\t" + "\t".join(f"{c['p']['mean'][k]:.4g}" for c in curves.values()))
with open("fig4.svg", "w") as out:
    out.write(study.plot("pfn_small_force"))
