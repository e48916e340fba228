#!/usr/bin/env python3
"""Roofline of the full-screen pass (scenes/perf/fullscreen.toml): the shader's
arithmetic a pixel against this machine's peak, and its memory traffic against the
measured bandwidth. Standard library, valgrind and objdump only.

    cargo build --release -p quadraster-lab --example cost_curves
    python3 scenes/perf/roofline.py [--size 160x90] [--timing-size 1920x1080]

How:
1. Instructions and flops a lane. `cost_curves --frame` draws one frame on one thread
   with the material's shader and again with a constant one; both run under
   `valgrind --tool=callgrind --dump-instr=yes`, which counts how often each
   instruction address ran. Addresses of the example binary are mapped to their
   mnemonics with `objdump -d` (the PIE runs at its link addresses under valgrind), and
   each is classed: packed single-precision arithmetic (`addps mulps subps divps
   sqrtps minps maxps`, `vfmadd*ps` = 2 flops a lane) counts 4 flops an xmm register
   (8 ymm, 16 zmm), scalar `*ss`/`*sd` 1. The difference between the two frames over
   the lanes shaded (live + helper) is the shader's cost a lane; everything else
   (setup, quads, depth, writes, scene loading) cancels. Code outside the binary (libm)
   is counted as instructions only, and listed.
2. Time a lane: the same two frames natively at --timing-size, median of 5 runs each,
   raster+shade of the standard frame less the constant one's, over the lanes.
3. Peak: the logical cores x the clock in /proc/cpuinfo x flops a cycle a core, for two
   FMA units (the Xeon server parts with AVX-512 have two; a VM does not say): AVX2
   2 x 8 x 2 = 32, AVX-512 2 x 16 x 2 = 64; without FMA (which would change the
   rounding, so the goldens: quadraster never contracts), an add and a mul port each
   as wide as the register: SSE 2 x 4 = 8, AVX2 2 x 8 = 16. The standard shader's
   pair path runs 8 lanes wide (AVX2, `src/lanes/f8.rs`), so "AVX2, no FMA" is the
   roof it can reach.
4. Memory: bytes a pixel the frame must move (colour f32x4 written 16, depth read and
   written 4 + 4, the resolve reading the tiles 16 and writing the image 16 = 56) against
   `cost_curves --bandwidth`.
"""
import argparse
import os
import re
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
EXE = os.path.join(ROOT, "target", "release", "examples", "cost_curves")
SCENE = os.path.join(HERE, "fullscreen.toml")

PACKED = {"addps", "subps", "mulps", "divps", "sqrtps", "minps", "maxps", "rcpps", "rsqrtps"}
SCALAR = {"addss", "subss", "mulss", "divss", "sqrtss", "minss", "maxss",
          "addsd", "subsd", "mulsd", "divsd", "sqrtsd", "minsd", "maxsd"}


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit("failed: %s\n%s%s" % (" ".join(cmd), r.stdout, r.stderr))
    return r.stdout + r.stderr


def lanes_of(out):
    m = re.search(r"(\d+) live \+ (\d+) helper lanes", out)
    return int(m.group(1)) + int(m.group(2))


def callgrind(shader, size, out_file):
    out = run(["valgrind", "--tool=callgrind", "--dump-instr=yes",
               "--callgrind-out-file=" + out_file, EXE, "--frame", SCENE,
               "--size", size, "--shader", shader])
    return lanes_of(out)


def self_costs(path):
    """{object: {address: self Ir}} from a callgrind file with --dump-instr=yes."""
    names, costs = {}, {}
    ob, addr, skip = None, 0, False
    for line in open(path):
        line = line.rstrip("\n")
        m = re.match(r"^ob=\((\d+)\)(?: (.*))?$", line)
        if m:
            if m.group(2):
                names[m.group(1)] = m.group(2)
            ob = names.get(m.group(1), m.group(1))
            continue
        m = re.match(r"^c?ob=\((\d+)\) (.*)$", line)
        if m:
            names[m.group(1)] = m.group(2)
            continue
        if line.startswith("calls="):
            skip = True  # the next cost line is the call's inclusive cost
            continue
        if not line or not (line[0] in "+-*" or line.startswith("0x")):
            continue
        parts = line.split()
        pos = parts[0]
        if pos.startswith("0x"):
            addr = int(pos, 16)
        elif pos[0] in "+-":
            addr += int(pos)
        if skip:
            skip = False
            continue
        if len(parts) >= 3:
            d = costs.setdefault(ob, {})
            d[addr] = d.get(addr, 0) + int(parts[-1])
    return costs


def mnemonics(exe):
    table = {}
    out = subprocess.run(["objdump", "-d", "--no-show-raw-insn", exe],
                         capture_output=True, text=True).stdout
    for line in out.splitlines():
        m = re.match(r"^\s*([0-9a-f]+):\s+(\S+)\s*(.*)$", line)
        if m:
            table[int(m.group(1), 16)] = (m.group(2), m.group(3))
    return table


def flops(mn, operands):
    width = 16 if "zmm" in operands else 8 if "ymm" in operands else 4
    base = mn[1:] if mn.startswith("v") else mn
    if base.startswith("fmadd") or base.startswith("fmsub") or base.startswith("fnmadd") \
            or base.startswith("fnmsub"):
        return ("packed", 2 * width) if base.endswith("ps") else ("scalar", 2)
    if base in PACKED:
        return ("packed", width)
    if base in SCALAR:
        return ("scalar", 1)
    return (None, 0)


def tally(costs, table, exe):
    t = {"instr": 0, "packed": 0, "scalar": 0, "flops": 0, "other_objects": {}}
    for ob, per in costs.items():
        n = sum(per.values())
        t["instr"] += n
        if ob != exe:
            t["other_objects"][ob] = n
            continue
        for a, c in per.items():
            mn, ops = table.get(a, ("?", ""))
            kind, f = flops(mn, ops)
            if kind:
                t[kind] += c
                t["flops"] += c * f
    return t


def median(v):
    v = sorted(v)
    return v[len(v) // 2]


def timing(size, runs=5):
    ms = {}
    lanes = 0
    for shader in ["standard", "constant"]:
        vals = []
        for _ in range(runs):
            out = run([EXE, "--frame", SCENE, "--size", size, "--shader", shader])
            vals.append(float(re.search(r"raster\+shade ([0-9.]+) ms", out).group(1)))
            lanes = lanes_of(out)
        ms[shader] = median(vals)
    return ms, lanes


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", default="160x90", help="frame size under valgrind")
    ap.add_argument("--timing-size", default="1920x1080")
    a = ap.parse_args()
    if not os.path.exists(EXE):
        sys.exit("build first: cargo build --release -p quadraster-lab --example cost_curves")
    table = mnemonics(EXE)
    res = {}
    # callgrind's profiles go to a private scratch folder, removed afterwards.
    with tempfile.TemporaryDirectory(prefix="roofline-") as scratch:
        for shader in ["standard", "constant"]:
            f = os.path.join(scratch, shader + ".callgrind")
            lanes = callgrind(shader, a.size, f)
            res[shader] = tally(self_costs(f), table, EXE)
    s, c = res["standard"], res["constant"]
    per = lambda k: (s[k] - c[k]) / lanes
    instr, fl = per("instr"), per("flops")
    print("full-screen pass, %s under callgrind, %d lanes (live + helper), one thread" % (a.size, lanes))
    print("shader a lane: %.0f instructions, %.0f flops (%.0f packed-single and %.0f scalar "
          "float instructions a lane)" % (instr, fl, per("packed"), per("scalar")))
    for ob, n in s["other_objects"].items():
        d = n - c["other_objects"].get(ob, 0)
        if abs(d) / lanes >= 1:
            print("  outside the binary: %s %.0f instructions a lane" % (ob, d / lanes))

    ms, tl = timing(a.timing_size)
    ns = (ms["standard"] - ms["constant"]) * 1e6 / tl
    cpu = open("/proc/cpuinfo").read()
    ghz = float(re.search(r"cpu MHz\s*:\s*([0-9.]+)", cpu).group(1)) / 1e3
    cores = os.cpu_count() or 1
    print("\ntiming at %s, one thread, median of 5: raster+shade %.1f ms with the shader, "
          "%.1f ms constant, %d lanes: %.1f ns a lane of shading" %
          (a.timing_size, ms["standard"], ms["constant"], tl, ns))
    gflops = fl / ns
    print("achieved: %.2f GFLOP/s on one core, %.2f instructions a cycle at %.2f GHz" %
          (gflops, instr / (ns * ghz), ghz))
    peaks = [("SSE, no FMA", 8), ("AVX2, no FMA", 16), ("AVX2 + FMA", 32), ("AVX-512 + FMA", 64)]
    for name, per_cycle in peaks:
        peak = ghz * per_cycle
        print("  %-17s peak %6.1f GFLOP/s a core (%5.1f for %d cores): at %.1f%% of it, "
              "the shader's flops alone would take %.2f ns a lane" %
              (name, peak, peak * cores, cores, 100 * gflops / peak, fl / peak))
    bw = run([EXE, "--bandwidth"])
    print("\n" + bw.strip())
    one = float(re.search(r"1 thread: ([0-9.]+) GB/s", bw).group(1))
    print("memory: 56 bytes a pixel at %.1f GB/s is %.1f ns a pixel; arithmetic intensity "
          "%.1f flops a byte" % (one, 56 / one, fl / 56))


if __name__ == "__main__":
    main()
