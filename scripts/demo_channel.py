#!/usr/bin/env python3
"""Demo: pressure-driven flow through a simple cubic array of fixed spheres.

A pressure drop along x drives water through a periodic array of spheres (periodic in y and z,
pressure faces at x = 0 and x = L). Writes to the output folder:
  flow.vti       density, pressure deviation, velocity and solid flag for ParaView
  velocity.png   speed in the mid plane z = const with the flow direction
  summary.json   flow rate, Darcy permeability (lattice and SI), Reynolds and Mach numbers

Usage: demo_channel.py [--out out/demo] [--steps 3000] [--precision double|float]
"""
import argparse
import json
import math
import os
import pathlib
import sys
import time

import numpy as np

import yadelbm


def sphere_array_mask(shape, spacing, radius):
    """Solid mask of spheres of `radius` cells centred in cubes of `spacing` cells."""
    x, y, z = (np.arange(n) + 0.5 for n in shape)
    X, Y, Z = np.meshgrid(x, y, z, indexing="ij")
    dx = (X % spacing) - spacing / 2
    dy = (Y % spacing) - spacing / 2
    dz = (Z % spacing) - spacing / 2
    return dx * dx + dy * dy + dz * dz < radius * radius


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="out/demo")
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--precision", default="double", choices=["double", "float"])
    ap.add_argument("--spacing", type=int, default=24, help="array period in cells (default 24)")
    args = ap.parse_args()
    if args.steps < 1:
        sys.exit(f"--steps = {args.steps}: must be >= 1")
    if args.spacing < 8:
        sys.exit(f"--spacing = {args.spacing}: must be >= 8 cells")
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    # Physical set-up: water, cells of 0.25 mm, spheres of 4.5 mm diameter in a 6 mm array.
    s = args.spacing
    dx = 0.25e-3
    conv = yadelbm.UnitConverter.from_tau(dx=dx, nu=1.0e-6, rho=1000.0, tau=0.8)
    shape = (4 * s, 2 * s, 2 * s)
    radius = 0.375 * s
    drho = 4e-3  # lattice density difference between inlet and outlet faces
    lat = yadelbm.Lattice(shape=shape, tau=conv.tau, collision="trt", precision=args.precision,
                          boundary=("pressure", "periodic", "periodic"),
                          rho_low=1 + drho / 2, rho_high=1 - drho / 2)
    mask = sphere_array_mask(shape, s, radius)
    lat.set_solid(mask)
    dp_lat = yadelbm.cs2 * drho
    print(f"demo: {shape[0]}x{shape[1]}x{shape[2]} cells, {mask.mean():.3f} solid, "
          f"{conv.describe()}")
    print(f"demo: pressure drop {conv.pressure_to_si(dp_lat):.3g} Pa over "
          f"{shape[0] * dx * 1e3:.1f} mm, {yadelbm.num_threads()} threads, {args.precision}")

    t0 = time.time()
    chunk = max(1, args.steps // 10)
    done = 0
    while done < args.steps:
        n = min(chunk, args.steps - done)
        lat.step(n)
        done += n
        d = lat.diagnostics()
        print(f"  step {done:6d}/{args.steps}  max Mach {d['max_mach']:.4f}  "
              f"mass {d['mass']:.6f}  {time.time() - t0:6.1f} s", flush=True)
    wall = time.time() - t0

    u = lat.velocity()
    rho = lat.density()
    fluid = ~mask
    # Superficial velocity: mass flow through the mid cross-section over its whole area.
    xm = shape[0] // 2
    q = float((rho[xm] * u[xm, :, :, 0]).sum()) / (shape[1] * shape[2])
    nu_lat = (lat.tau - 0.5) / 3
    k_lat = nu_lat * q * shape[0] / dp_lat  # Darcy: q = k / (rho nu) * dp / L
    k_si = k_lat * dx * dx
    umax = float(np.sqrt((u ** 2).sum(axis=-1)).max())
    re = conv.velocity_to_si(q) * (2 * radius * dx) / conv.nu
    lat.write_vti(str(out / "flow.vti"), spacing=dx)

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    zm = s // 2  # a plane through sphere centres
    speed = np.sqrt((u[:, :, zm, :2] ** 2).sum(axis=-1))
    speed[mask[:, :, zm]] = np.nan
    fig, ax = plt.subplots(figsize=(10, 3.2))
    ext = [0, shape[0] * dx * 1e3, 0, shape[1] * dx * 1e3]
    im = ax.imshow(conv.velocity_to_si(speed).T * 1e3, origin="lower", extent=ext, cmap="viridis")
    yy, xx = np.mgrid[0:shape[1]:4, 0:shape[0]:4]
    ax.quiver((xx + 0.5) * dx * 1e3, (yy + 0.5) * dx * 1e3, u[::4, ::4, zm, 0].T, u[::4, ::4, zm, 1].T,
              color="w", scale=None, width=0.002)
    ax.set_xlabel("x (mm), flow direction")
    ax.set_ylabel("y (mm)")
    ax.set_title(f"speed in the plane z = {(zm + 0.5) * dx * 1e3:.2f} mm after {args.steps} steps")
    fig.colorbar(im, ax=ax, label="|u| (mm/s)")
    fig.tight_layout()
    fig.savefig(out / "velocity.png", dpi=120)

    summary = {
        "case": "pressure-driven flow through a simple cubic array of spheres",
        "shape": shape, "solid_fraction": float(mask.mean()), "steps": args.steps,
        "precision": args.precision, "tau": lat.tau, "dx_m": dx, "dt_s": conv.dt,
        "pressure_drop_pa": conv.pressure_to_si(dp_lat),
        "superficial_velocity_m_s": conv.velocity_to_si(q),
        "darcy_permeability_lattice": k_lat, "darcy_permeability_m2": k_si,
        "reynolds_sphere": re, "max_mach": umax / math.sqrt(yadelbm.cs2),
        "wall_s": wall, "mlups": lat.cells * args.steps / wall / 1e6,
        "files": ["flow.vti", "velocity.png", "summary.json"],
    }
    with open(out / "summary.json", "w") as f:
        json.dump(summary, f, indent=2)
    print(f"demo: superficial velocity {summary['superficial_velocity_m_s']:.3e} m/s, "
          f"permeability {k_si:.3e} m^2, Re {re:.3f}, max Mach {summary['max_mach']:.4f}")
    print(f"demo: wrote {out}/flow.vti, velocity.png, summary.json ({wall:.1f} s)")


if __name__ == "__main__":
    main()
