#!/usr/bin/env python3
"""A scaling model of the lattice in slabs over MPI ranks (lbm/slab.hpp) from a measured update
rate per rank and a network's bandwidth and latency.

Per lattice step a rank sweeps its owned planes plus the planes it holds beside them (the halo
planes, and with bitwise results the padding planes of slab_layout), then sends one halo plane to
each neighbour (5 of the 19 populations; 19 where x or y has pressure faces) and takes part in one
allreduce of the step's outcome. The exchange is not overlapped with the sweep. Efficiency is the
time of one rank sweeping the whole lattice over P times the time of the slowest rank.

    /usr/bin/python3 scripts/slab_scaling_model.py [--rate MLUPS] [--bandwidth GB/s] [--latency us]

--rate: the update rate of one rank with every rank of the machine busy (default 52 MLUPS: one
core of this machine in float with the other core busy, from `OMP_NUM_THREADS=1 mpirun -np 2
build-mpi/bench/slab_bench 120 float`: 61 planes of 14,400 cells in 16.8 ms); --bandwidth and
--latency: the network's (defaults 12 GB/s and 2 us, an assumed 100 Gb/s InfiniBand link; the
exchange over shared memory here is measured by slab_bench).
"""
import argparse
import math


def layout(nz, ranks, r, plane, value_bytes, bitwise, wrap=False):
    """Rank r's (owned planes, planes below, planes above): the rule of lbm::slab_layout."""
    z0, z1 = r * nz // ranks, (r + 1) * nz // ranks
    if ranks == 1:
        return z1 - z0, 0, 0
    lanes = 64 // value_bytes
    period = lanes // math.gcd(plane % lanes, lanes) if bitwise else 1
    side = 2 if period > 1 and not wrap else 1
    lo = 0
    if r > 0 or wrap:
        lo = side
        while (lo - z0) % period:
            lo += 1
    hi = side if (r < ranks - 1 or wrap) else 0
    return z1 - z0, lo, hi


def model(n, ranks, rate, bandwidth, latency, value_bytes=4, bitwise=True, directions=5):
    plane = n * n
    t_one = n * plane / rate
    worst, halo_bytes, extra_max = 0.0, 0.0, 0
    for r in range(ranks):
        own, lo, hi = layout(n, ranks, r, plane, value_bytes, bitwise)
        sweep = (own + lo + hi) * plane / rate
        neighbours = (lo > 0) + (hi > 0)
        msg = directions * plane * value_bytes
        comm = 2 * (latency + msg / bandwidth) + math.ceil(math.log2(ranks)) * latency if ranks > 1 else 0.0
        worst = max(worst, sweep + comm)
        halo_bytes = max(halo_bytes, neighbours * msg)
        extra_max = max(extra_max, lo + hi)
    return {"efficiency": t_one / (ranks * worst), "halo_bytes": halo_bytes, "extra_planes": extra_max,
            "planes_per_rank": n / ranks, "step_s": worst}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rate", type=float, default=52.0, help="update rate of one rank, MLUPS (default 52)")
    ap.add_argument("--bandwidth", type=float, default=12.0, help="network bandwidth, GB/s (default 12)")
    ap.add_argument("--latency", type=float, default=2.0, help="network latency, us (default 2)")
    a = ap.parse_args()
    for name, v in (("rate", a.rate), ("bandwidth", a.bandwidth)):
        if not (math.isfinite(v) and v > 0):
            ap.error(f"--{name} = {v}: must be finite and > 0")
    if not (math.isfinite(a.latency) and a.latency >= 0):
        ap.error(f"--latency = {a.latency}: must be finite and >= 0")
    rate, bw, lat = a.rate * 1e6, a.bandwidth * 1e9, a.latency * 1e-6
    print(f"slab scaling model: {a.rate:g} MLUPS per rank, {a.bandwidth:g} GB/s, {a.latency:g} us; float, "
          "5 populations per halo plane, exchange not overlapped")
    print("| lattice | ranks | planes per rank | extra planes swept (bitwise / not) | halo bytes per step and rank "
          "| efficiency bitwise | efficiency not bitwise |")
    print("|---|---|---|---|---|---|---|")
    for n in (169, 370):
        for p in (16, 64):
            b, nb = model(n, p, rate, bw, lat), model(n, p, rate, bw, lat, bitwise=False)
            print(f"| {n}³ | {p} | {b['planes_per_rank']:.1f} | {b['extra_planes']} / {nb['extra_planes']} | "
                  f"{b['halo_bytes'] / 1e6:.2f} MB | {b['efficiency']:.2f} | {nb['efficiency']:.2f} |")


if __name__ == "__main__":
    main()
