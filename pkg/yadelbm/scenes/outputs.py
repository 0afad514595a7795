"""Output writers of the suffusion scenes: the eroded-mass history (CSV, PNG), the eroded grains
(CSV), the particles (VTK) and JSON summaries."""
import csv
import json
import os

from .. import _runner


def write_history(path, rows):
    """eroded.csv: time_s, eroded_mass_fraction, eroded_grains (rows of Stage.run)."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time_s", "eroded_mass_fraction", "eroded_grains"])
        w.writerows(rows)


def write_eroded_grains(path, records, t0=0.0):
    """eroded_grains.csv: id, time_s (since t0, s), mass_kg, exit_face (an ErosionTracker's records)."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["id", "time_s", "mass_kg", "exit_face"])
        w.writerows([(i, t - t0, m, face) for i, t, m, face in records])


def export_particles(prefix):
    """The spheres with their radii as VTK (prefix-spheres-00000000.vtk, for ParaView)."""
    _runner.yade("yadelbm.scenes.outputs.export_particles")
    from yade import export
    export.VTKExporter(prefix).exportSpheres(what=dict(radius="b.shape.radius"))


def plot_history(path, rows, title):
    """eroded.png: eroded fines (% of the fines mass) against time (ms)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot([r[0] * 1e3 for r in rows], [100 * r[1] for r in rows], "-o", ms=3)
    ax.set_xlabel("time of suffusion (ms)")
    ax.set_ylabel("eroded fines (% of fines mass)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def write_json(path, data):
    """JSON with indent 2; values JSON cannot hold are written as str()."""
    with open(path, "w") as f:
        json.dump(data, f, indent=2, default=str)


def run_folder(out, name):
    """Creates out/name (and out) and returns it."""
    folder = os.path.join(out, name)
    os.makedirs(folder, exist_ok=True)
    return folder
