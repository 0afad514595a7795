"""Output writers of the suffusion scenes: the eroded-mass history (CSV, PNG), the eroded grains
(CSV), the particles (VTK) and JSON summaries."""
import csv
import json
import os
import shutil

from .. import ConfigError, _runner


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


def _folder_problem(out, folder):
    """What stops folder (under out) from being a folder, or None."""
    if os.path.exists(out) and not os.path.isdir(out):
        return f"out = {out!r} is a file, not a folder: give a folder for the outputs"
    if os.path.exists(folder) and not os.path.isdir(folder):
        return f"{folder} is a file, not a folder: give another out"
    return None


def run_folder(out, name):
    """Creates out/name (and out) and returns it; ConfigError (naming the path and the cause)
    when out or out/name is a file or cannot be created."""
    folder = os.path.join(out, name)
    problem = _folder_problem(out, folder)
    if problem:
        raise ConfigError(problem)
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as e:
        raise ConfigError(f"out = {out!r}: cannot create {folder} ({e.strerror or e})") from e
    return folder


def results_folder(out, name, overwrite=False):
    """out/name for the results of one run, created; (folder, entries removed). A folder that
    already holds something (an earlier run's results) is refused with a ConfigError naming it and
    what it holds, unless overwrite: then its contents are removed first (the entries are
    returned, for the log), so that no stale file of the earlier run is left among the new ones."""
    folder = os.path.join(out, name)
    problem = _folder_problem(out, folder)
    if problem:
        raise ConfigError(problem)
    held = sorted(os.listdir(folder)) if os.path.isdir(folder) else []
    if held and not overwrite:
        shown = ", ".join(held[:6]) + (f", ... ({len(held)} in all)" if len(held) > 6 else "")
        raise ConfigError(f"{folder} holds the results of an earlier run ({shown}): give another out (a new "
                          "folder) or overwrite=1 to replace them")
    try:
        for e in held:
            p = os.path.join(folder, e)
            if os.path.isdir(p) and not os.path.islink(p):
                shutil.rmtree(p)
            else:
                os.remove(p)
        os.makedirs(folder, exist_ok=True)
    except OSError as e:
        raise ConfigError(f"out = {out!r}: cannot prepare {folder} ({e.strerror or e})") from e
    return folder, held
