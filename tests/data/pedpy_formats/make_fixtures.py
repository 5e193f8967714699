"""Write the PedPy-format fixtures from truth.csv, each by hand after the
format's documentation and PedPy 1.5.1's loader (pedpy/io/*.py).

    python make_fixtures.py          # rewrites the files next to this script

truth.csv (frame,agent,x,y; metres, 10 fps) is the reference every fixture
must read back to: 4 individuals over frames 0..29, ids 1, 2, 3, 7; agent 2
leaves after frame 19, agent 3 enters at frame 5.  Times are frame / 10 s.
"""
from __future__ import annotations

import csv
import json
import sqlite3
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
FPS = 10


def truth_rows():
    rows = []
    for f in range(30):
        t = f / FPS
        rows.append((f, 1, 0.5 + 1.2 * t, 1.0 + 0.25 * np.sin(t)))          # walks +x
        if f <= 19:
            rows.append((f, 2, 9.0 - 1.0 * t, 2.0 + 0.1 * t))               # walks -x, leaves
        if f >= 5:
            rows.append((f, 3, 1.0 + 0.8 * (t - 0.5), 4.0 - 0.6 * (t - 0.5)))  # enters late
        rows.append((f, 7, 5.0 + 0.02 * np.cos(3 * t), 5.0 + 0.005 * (f % 4)))  # nearly still
    rows = [(f, a, round(float(x), 3), round(float(y), 3)) for f, a, x, y in rows]
    return sorted(rows)


def write_truth(rows):
    with open(HERE / "truth.csv", "w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(["frame", "agent", "x", "y"])
        w.writerows(rows)


def by_agent(rows):
    out = {}
    for f, a, x, y in rows:
        out.setdefault(a, []).append((f, x, y))
    return out


def t_text(f):
    return f"{f / FPS:.1f}"


def write_vadere(rows):
    """Vadere 2.x postvis.traj: space-separated, one row per footstep with the
    step's start and end; PedPy reads pedestrianId, simTime, startX, startY
    (matched by substring, so the '-PID' suffixes Vadere adds are fine) and
    interpolates the event-driven steps linearly onto the frame rate.  Each
    step here runs half a frame, so there are events between frames."""
    lines = ["#IDXCOLUMN=1,DATACOLUMN=7,SEPARATOR=' '",
             "pedestrianId simTime endTime-PID1 startX-PID1 startY-PID1 endX-PID1 endY-PID1 targetId-PID2"]
    events = []
    for a, tr in by_agent(rows).items():
        for (f0, x0, y0), (f1, x1, y1) in zip(tr[:-1], tr[1:]):
            xm, ym = (x0 + x1) / 2, (y0 + y1) / 2
            events.append((f0 / FPS, (f0 + 0.5) / FPS, a, x0, y0, xm, ym))
            events.append(((f0 + 0.5) / FPS, f1 / FPS, a, xm, ym, x1, y1))
        f, x, y = tr[-1]      # the last step starts on the last frame (it walks into the target)
        events.append((f / FPS, (f + 0.5) / FPS, a, x, y, x + 0.01, y))
    for t0, t1, a, x0, y0, x1, y1 in sorted(events, key=lambda e: (e[2], e[0])):
        lines.append(f"{a} {t0:.2f} {t1:.2f} {x0:.4f} {y0:.4f} {x1:.4f} {y1:.4f} 1")
    (HERE / "vadere_postvis.traj").write_text("\n".join(lines) + "\n")


def write_viswalk(rows):
    """PTV Viswalk pedestrian record (attribute file): first line $VISION,
    comment lines start with '*', the header names the columns after
    '$PEDESTRIAN:', separator ';'.  PedPy needs NO, SIMSEC, COORDCENTX,
    COORDCENTY and derives the frame rate from SIMSEC."""
    lines = ["$VISION",
             "* File: stviz_fixture.inpx",
             "* Comment: hand-made fixture for stviz (4 pedestrians, 3 s)",
             "* Date: 2025-01-01",
             "* Application: Viswalk",
             "*",
             "* Table: Pedestrians In Network",
             "*",
             "* NO: Number",
             "* SIMSEC: Simulation second",
             "* COORDCENTX: Coordinate centre (x)",
             "* COORDCENTY: Coordinate centre (y)",
             "* COORDCENTZ: Coordinate centre (z)",
             "*",
             "$PEDESTRIAN:SIMSEC;NO;COORDCENTX;COORDCENTY;COORDCENTZ"]
    for f, a, x, y in rows:
        lines.append(f"{t_text(f)};{a};{x:.3f};{y:.3f};0.000")
    (HERE / "viswalk.att").write_text("\n".join(lines) + "\n")


def write_pathfinder_csv(rows):
    """Thunderhead Pathfinder occupant CSV: comma-separated, header then a
    unit line (PedPy drops rows whose t is not a number); needs id, t, x, y."""
    lines = ["t,id,name,x,y,z,speed", "s,,,m,m,m,m/s"]
    for f, a, x, y in sorted(rows, key=lambda r: (r[1], r[0])):
        lines.append(f"{t_text(f)},{a},Occupant {a},{x:.3f},{y:.3f},0.0,1.0")
    (HERE / "pathfinder.csv").write_text("\n".join(lines) + "\n")


def write_pathfinder_json(rows):
    """Pathfinder JSON: agent id -> time (s, as text) -> {"position": {x, y, z}}."""
    doc = {}
    for f, a, x, y in rows:
        doc.setdefault(str(a), {})[t_text(f)] = {"position": {"x": x, "y": y, "z": 0.0}}
    (HERE / "pathfinder.json").write_text(json.dumps(doc, separators=(",", ":")) + "\n")


def write_crowdit(rows):
    """crowd:it floor CSV: comma-separated, needs pedID, time, posX, posY."""
    lines = ["pedID,time,posX,posY,posZ"]
    for f, a, x, y in rows:
        lines.append(f"{a},{t_text(f)},{x:.3f},{y:.3f},0.0")
    (HERE / "crowdit.csv").write_text("\n".join(lines) + "\n")


def write_pedpy_txt(rows):
    """PedPy's / PeTrack's text layout: '#' comment header with the frame rate
    ("framerate") and the unit ("x/cm" or "x/m"); whitespace columns
    id frame x y z.  Written in cm, as PeTrack does."""
    lines = ["# PeTrack project: stviz_fixture.pet",
             "# framerate: 10.0 fps",
             "# id frame x/cm y/cm z/cm"]
    for f, a, x, y in sorted(rows, key=lambda r: (r[1], r[0])):
        lines.append(f"{a}\t{f}\t{x * 100:.1f}\t{y * 100:.1f}\t175.0")
    (HERE / "pedpy.txt").write_text("\n".join(lines) + "\n")


def write_pda(rows):
    """Pedestrian Dynamics Data Archive HDF5: dataset 'trajectory' (compound
    id, frame, x, y, z; metres) with attribute fps; root attribute wkt_geometry."""
    import h5py
    arr = np.array([(a, f, x, y, 1.75) for f, a, x, y in rows],
                   dtype=[("id", "<i8"), ("frame", "<i8"), ("x", "<f8"), ("y", "<f8"), ("z", "<f8")])
    with h5py.File(HERE / "pda.h5", "w", track_order=True) as h:
        d = h.create_dataset("trajectory", data=arr)
        d.attrs["fps"] = float(FPS)
        h.attrs["wkt_geometry"] = "POLYGON ((-1 -1, 12 -1, 12 7, -1 7, -1 -1))"


def write_jupedsim(rows):
    """JuPedSim SqliteTrajectoryWriter output, database version 2."""
    path = HERE / "jupedsim.sqlite"
    path.unlink(missing_ok=True)
    con = sqlite3.connect(path)
    con.execute("PRAGMA page_size = 512")
    con.executescript("""
        CREATE TABLE trajectory_data (frame INTEGER NOT NULL, id INTEGER NOT NULL,
            pos_x REAL NOT NULL, pos_y REAL NOT NULL, ori_x REAL NOT NULL, ori_y REAL NOT NULL);
        CREATE TABLE metadata(key TEXT NOT NULL UNIQUE PRIMARY KEY, value TEXT NOT NULL);
        CREATE TABLE geometry(hash INTEGER NOT NULL, wkt TEXT NOT NULL);
        CREATE UNIQUE INDEX geometry_hash on geometry(hash);
        CREATE TABLE frame_data(frame INTEGER NOT NULL, geometry_hash INTEGER NOT NULL);
        CREATE INDEX frame_id_idx ON trajectory_data(frame, id);
    """)
    wkt = "POLYGON ((-1 -1, 12 -1, 12 7, -1 7, -1 -1))"
    con.executemany("INSERT INTO metadata VALUES(?, ?)",
                    [("version", "2"), ("fps", "10.0"), ("xmin", "-1"), ("xmax", "12"),
                     ("ymin", "-1"), ("ymax", "7")])
    con.execute("INSERT INTO geometry VALUES(?, ?)", (1, wkt))
    con.executemany("INSERT INTO frame_data VALUES(?, ?)", [(f, 1) for f in range(30)])
    con.executemany("INSERT INTO trajectory_data VALUES(?, ?, ?, ?, 1.0, 0.0)",
                    [(float(f), a, x, y) for f, a, x, y in rows])   # JuPedSim writes a float frame
    con.commit()
    con.execute("VACUUM")
    con.close()


if __name__ == "__main__":
    rows = truth_rows()
    write_truth(rows)
    for w in (write_vadere, write_viswalk, write_pathfinder_csv, write_pathfinder_json,
              write_crowdit, write_pedpy_txt, write_pda, write_jupedsim):
        w(rows)
    for p in sorted(HERE.iterdir()):
        print(f"{p.stat().st_size:7d}  {p.name}")
