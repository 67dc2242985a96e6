#!/usr/bin/env python3
"""granular against LAMMPS on the identical scene, side by side.

For each scene (a settled mu = 0.5 Hooke packing on a periodic rough base, made by
granular-scene-bench pour and written as a LAMMPS data file), runs K steps in granular
(T threads) and in LAMMPS (T MPI ranks, `processors * * 1`), alternating, REPEAT times each,
and prints particle-steps per second (mobile particles x steps / wall seconds) as medians and
the ratio. The Verlet skin is a speed setting, not physics: with --skins 0.05,0.15,0.3 both
engines run at each skin (the same skin side by side), and a last table compares each engine at
its own fastest skin. Usage:

  tests/bench/side_by_side.py --bench build/tests/bench/granular-scene-bench \
      [--scenes 2000:10,8000:20,32000:40@8000:20,128000:80@8000:20] [--steps 5000] [--repeat 3] [--threads 1,2] [--skins 0.15]
      [--workdir DIR]
"""
import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import time

KN, GAMMA_N, MU, DT = 2e5, 50.0, 0.5, 1e-4


def lammps_input(data, steps, skin):
    kt = KN * 2.0 / 7.0
    return f"""units lj
atom_style sphere
boundary p p f
processors * * 1
comm_modify vel yes
read_data {data}
group mobile type 1
group frozen type 2
neighbor {skin} bin
neigh_modify delay 0 every 1 check yes exclude type 2 2
pair_style gran/hooke/history {KN} {kt} {GAMMA_N} 0.0 {MU} 1
pair_coeff * *
fix integrate mobile nve/sphere
fix weight mobile gravity 1.0 vector 0 0 -1
fix base frozen freeze
fix floor all wall/gran hooke/history {KN} {kt} {GAMMA_N} 0.0 {MU} 1 zplane 0.0 NULL
timestep {DT}
thermo {steps}
run {steps}
"""


def tile_data(source, target, times):
    """Writes `target`: the periodic packing of `source` repeated times x times in x and y
    (atom ids renumbered, types, diameters, densities, velocities and spins kept). A settled
    periodic packing tiled is still a settled packing: the 32 000 and 128 000 scenes of the
    scaling table come from the poured 8000 one this way (history-free, as any data file)."""
    with open(source) as f:
        lines = f.read().splitlines()
    box = {}
    atoms, velocities, section = [], [], None
    for line in lines:
        s = line.split("#")[0].strip()
        if not s:
            continue
        parts = s.split()
        if len(parts) == 4 and parts[2] in ("xlo", "ylo", "zlo"):
            box[parts[2][0]] = (float(parts[0]), float(parts[1]))
            continue
        if s[0].isalpha():
            section = parts[0]
            continue
        if section == "Atoms":
            atoms.append(parts)
        elif section == "Velocities":
            velocities.append(parts)
    lx = box["x"][1] - box["x"][0]
    ly = box["y"][1] - box["y"][0]
    by_id = {v[0]: v[1:] for v in velocities}
    out_atoms, out_vel = [], []
    next_id = 1
    for a in range(times):
        for b in range(times):
            for at in atoms:
                x = float(at[4]) + a * lx
                y = float(at[5]) + b * ly
                out_atoms.append("%d %s %s %s %.17g %.17g %s" % (next_id, at[1], at[2], at[3], x, y, at[6]))
                out_vel.append("%d %s" % (next_id, " ".join(by_id.get(at[0], ["0"] * 6))))
                next_id += 1
    with open(target, "w") as f:
        f.write("granular packing tiled %dx%d from %s\n\n" % (times, times, os.path.basename(source)))
        f.write("%d atoms\n2 atom types\n\n" % len(out_atoms))
        f.write("%.17g %.17g xlo xhi\n" % (box["x"][0], box["x"][0] + times * lx))
        f.write("%.17g %.17g ylo yhi\n" % (box["y"][0], box["y"][0] + times * ly))
        f.write("%.17g %.17g zlo zhi\n\n" % box["z"])
        f.write("Atoms # sphere\n\n" + "\n".join(out_atoms) + "\n\nVelocities\n\n" + "\n".join(out_vel) + "\n")


def mobile_count(data):
    n = 0
    with open(data) as f:
        section = None
        for line in f:
            s = line.split("#")[0].strip()
            if not s:
                continue
            if s[0].isalpha():
                section = s.split()[0]
                continue
            if section == "Atoms" and s.split()[1] == "1":
                n += 1
    return n


def run_lammps(workdir, data, steps, ranks, skin):
    path = os.path.join(workdir, "in.bench")
    with open(path, "w") as f:
        f.write(lammps_input(data, steps, skin))
    log_path = os.path.join(workdir, "log.lammps")
    cmd = ["lmp", "-in", path, "-log", log_path, "-screen", "none"]
    if ranks > 1:
        cmd = ["mpirun", "--allow-run-as-root", "-np", str(ranks)] + cmd
    subprocess.run(cmd, cwd=workdir, capture_output=True, text=True, check=True)
    with open(os.path.join(workdir, "log.lammps")) as f:
        log = f.read()
    m = re.search(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps", log)
    if not m:
        raise RuntimeError("no loop time in the LAMMPS log:\n" + log[-2000:])
    return float(m.group(1))


def peak_rss_mb(cmd, cwd=None):
    """Runs cmd under /usr/bin/time and returns its peak resident set size [MB]."""
    r = subprocess.run(["/usr/bin/time", "-f", "MAXRSS %M"] + cmd, cwd=cwd, capture_output=True, text=True,
                       check=True)
    return float(re.findall(r"MAXRSS (\d+)", r.stderr)[-1]) / 1024.0


def memory_row(bench, workdir, data, box):
    """Peak memory of a 100-step run on 1 thread / 1 rank, each engine."""
    path = os.path.join(workdir, "in.memory")
    with open(path, "w") as f:
        f.write(lammps_input(data, 100, 0.15))
    theirs = peak_rss_mb(["lmp", "-in", path, "-log", "none", "-screen", "none"], cwd=workdir)
    ours = peak_rss_mb([bench, "run", data, "--box", str(box), "--mu", str(MU), "--steps", "100", "--threads", "1"])
    return ours, theirs


def run_granular(bench, data, box, steps, threads, skin):
    out = subprocess.run([bench, "run", data, "--box", str(box), "--mu", str(MU), "--steps",
                          str(steps), "--threads", str(threads), "--skin", str(skin)],
                         capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])["wall_s"]


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--bench", required=True, help="path of granular-scene-bench")
    p.add_argument("--scenes", default="2000:10,8000:20",
                   help="N:L,... (N particles on L x L, poured); N:L@M:l tiles the M-particle scene")
    p.add_argument("--steps", type=int, default=5000)
    p.add_argument("--work", type=float, default=0.0,
                   help="particle-steps per run: steps = max(100, WORK / N) for each scene (overrides "
                        "--steps; equal work at every size, for the scaling table)")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--threads", default="1,2")
    p.add_argument("--skins", default="0.15", help="Verlet skins [d], both engines at each")
    p.add_argument("--workdir", default="bench-work")
    p.add_argument("--memory", action="store_true",
                   help="also measure each engine's peak memory (1 thread / 1 rank, 100 steps)")
    args = p.parse_args()
    os.makedirs(args.workdir, exist_ok=True)
    workdir = os.path.abspath(args.workdir)
    skins = [float(x) for x in args.skins.split(",")]
    print("%-8s %-6s %-8s %-6s %14s %14s %7s" % ("N", "base", "threads", "skin", "granular p-s/s",
                                               "LAMMPS p-s/s", "ratio"))
    best = {}
    memory = []
    rates = {}  # (mobile, threads, skin) -> (granular, LAMMPS) particle-steps/s
    for scene in args.scenes.split(","):
        n, box = scene.split(":", 1)
        data = os.path.join(workdir, "scene-%s.data" % n)
        if not os.path.exists(data) and "@" in box:
            # N:L@M:l tiles the poured M-particle scene on l x l (L/l) x (L/l) times
            box, source = box.split("@")
            m, small = source.split(":")
            times = int(round(float(box) / float(small)))
            src = os.path.join(workdir, "scene-%s.data" % m)
            if not os.path.exists(src):
                subprocess.run([args.bench, "pour", "--n", m, "--box", small, "--mu", str(MU), "--threads",
                                "2", "--out", src], check=True, stdout=subprocess.DEVNULL)
            tile_data(src, data, times)
        elif "@" in box:
            box = box.split("@")[0]
        if not os.path.exists(data):
            t0 = time.time()
            subprocess.run([args.bench, "pour", "--n", n, "--box", box, "--mu", str(MU), "--threads", "2",
                            "--out", data], check=True, stdout=subprocess.DEVNULL)
            print("# poured N=%s in %.0f s" % (n, time.time() - t0), file=sys.stderr)
        mobile = mobile_count(data)
        if args.memory:
            memory.append((mobile, box) + memory_row(args.bench, workdir, data, box))
        steps = max(100, int(round(args.work / mobile))) if args.work > 0 else args.steps
        for threads in [int(t) for t in args.threads.split(",")]:
            for skin in skins:
                ours, theirs = [], []
                for _ in range(args.repeat):  # alternate, so that machine noise hits both
                    theirs.append(run_lammps(workdir, data, steps, threads, skin))
                    ours.append(run_granular(args.bench, data, box, steps, threads, skin))
                g = mobile * steps / statistics.median(ours)
                l = mobile * steps / statistics.median(theirs)
                print("%-8d %-6s %-8d %-6g %14.3g %14.3g %7.2f   (%d steps)" % (
                    mobile, box + "x" + box, threads, skin, g, l, g / l, steps), flush=True)
                rates[(mobile, threads, skin)] = (g, l)
                key = (mobile, box, threads)
                bg, sg, bl, sl = best.get(key, (0.0, None, 0.0, None))
                best[key] = (max(bg, g), skin if g > bg else sg, max(bl, l), skin if l > bl else sl)
    sizes = sorted({k[0] for k in rates})
    thread_counts = sorted({k[1] for k in rates})
    if len(sizes) > 1:
        print("\ntime per particle-step [ns] (largest / smallest over the sizes):")
        for threads in thread_counts:
            for skin in skins:
                for name, e in (("granular", 0), ("LAMMPS", 1)):
                    ns = [1e9 / rates[(n, threads, skin)][e] for n in sizes if (n, threads, skin) in rates]
                    print("  %-8s %d thread(s), skin %g: %s   (%.2f)" % (
                        name, threads, skin, " ".join("%.1f" % x for x in ns), max(ns) / min(ns)))
    if 1 in thread_counts and len(thread_counts) > 1:
        print("\nspeed-up over 1 thread / 1 rank:")
        for threads in thread_counts[1:]:
            for skin in skins:
                for name, e in (("granular", 0), ("LAMMPS", 1)):
                    ups = ["N %d: %.2f" % (n, rates[(n, threads, skin)][e] / rates[(n, 1, skin)][e])
                           for n in sizes if (n, threads, skin) in rates and (n, 1, skin) in rates]
                    print("  %-8s %d threads, skin %g: %s" % (name, threads, skin, ", ".join(ups)))
    if memory:
        print("\npeak memory (1 thread / 1 rank, 100 steps; per particle = the growth from the previous row):")
        print("%-8s %-6s %12s %12s %16s %16s" % ("N", "base", "granular MB", "LAMMPS MB", "granular kB/p",
                                                 "LAMMPS kB/p"))
        for k, (mobile, box, ours, theirs) in enumerate(memory):
            if k == 0:
                per = ("%16s %16s" % ("-", "-"))
            else:
                dn = mobile - memory[k - 1][0]
                per = "%16.3f %16.3f" % ((ours - memory[k - 1][2]) * 1024.0 / dn,
                                         (theirs - memory[k - 1][3]) * 1024.0 / dn)
            print("%-8d %-6s %12.1f %12.1f %s" % (mobile, box + "x" + box, ours, theirs, per))
    if len(skins) > 1:
        print("\neach at its fastest skin:")
        print("%-8s %-6s %-8s %20s %20s %7s" % ("N", "base", "threads", "granular p-s/s (skin)",
                                               "LAMMPS p-s/s (skin)", "ratio"))
        for (mobile, box, threads), (g, sg, l, sl) in best.items():
            print("%-8d %-6s %-8d %13.3g (%4g) %13.3g (%4g) %7.2f" % (mobile, box + "x" + box, threads,
                                                                    g, sg, l, sl, g / l))


if __name__ == "__main__":
    main()
