#!/usr/bin/env python3
"""Regenerates the broken-mocap corpus in this folder from real files.

Sources: the bundled CMU BVH take `data/cmu/02_01.bvh`, the bundled exp-map take
`data/cmu-expmap/walking/walking_1.txt.gz` and its `skeleton_cmu38.txt`, and the DeepMimic clip
`humanoid3d_walk.txt` from the shared data set (`/work/shared/data/deepmimic-pybullet`).
Each output is cut to a few frames and then edited into one failure kind; the expected error
kind and line of every file are asserted by `tests/tests/broken_mocap.rs`.
Run from anywhere: python3 tests/data/broken/make_corpus.py
"""
import gzip, os, pathlib

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent.parent.parent
SHARED = pathlib.Path(os.environ.get("MOGRAPH_SHARED_DATA", "/work/shared/data"))

def write(name, text):
    data = text if isinstance(text, bytes) else text.encode()
    (HERE / name).write_bytes(data)

# --- BVH: header (lines 1-187, "MOTION" on 185) plus the first 3 frames ----------------------
bvh = (ROOT / "data/cmu/02_01.bvh").read_text().splitlines()
motion = bvh.index("MOTION")
head, frames = bvh[:motion], bvh[motion + 3:motion + 6]
def bvh_file(frames_line="Frames: 3", time_line="Frame Time: 0.008333", body=None):
    return "\n".join(head + ["MOTION", frames_line, time_line] + (frames if body is None else body)) + "\n"

write("bvh_ok_3_frames.bvh", bvh_file())                         # control: loads
write("bvh_truncated_header.bvh", "\n".join(head[:100]) + "\n")  # cut inside the hierarchy
write("bvh_no_motion_section.bvh", "\n".join(head) + "\n")      # hierarchy but no MOTION
write("bvh_truncated_motion.bvh", bvh_file(frames_line="Frames: 10"))
write("bvh_huge_frame_claim.bvh", bvh_file(frames_line="Frames: 2000000000"))
f = [l.split() for l in frames]
write("bvh_missing_channel.bvh", bvh_file(body=[frames[0], " ".join(f[1][:-1]), frames[2]]))
write("bvh_extra_channel.bvh", bvh_file(body=[frames[0], frames[1], " ".join(f[2] + ["0.5"])]))
write("bvh_nan.bvh", bvh_file(body=[frames[0], " ".join(f[1][:7] + ["nan"] + f[1][8:]), frames[2]]))
write("bvh_inf.bvh", bvh_file(body=[" ".join(["inf"] + f[0][1:]), frames[1], frames[2]]))
write("bvh_overflow.bvh", bvh_file(body=[frames[0], frames[1], " ".join(f[2][:3] + ["1e999"] + f[2][4:])]))
# Finite, but the root 1e10 units (about 5.6e8 m) out: past what a blob holds (1e6 m).
write("bvh_far_root.bvh", bvh_file(body=[" ".join(["1e10"] + f[0][1:]), frames[1], frames[2]]))
write("bvh_zero_frame_time.bvh", bvh_file(time_line="Frame Time: 0"))
write("bvh_negative_frame_time.bvh", bvh_file(time_line="Frame Time: -0.008333"))
write("bvh_bad_number.bvh", bvh_file(body=[frames[0], " ".join(["12,5"] + f[1][1:]), frames[2]]))
# Joints renamed: parses, but no known skeleton family -> no canonical mapping.
renamed, k = [], 0
for l in bvh_file().splitlines():
    s = l.strip()
    if s.startswith("ROOT ") or s.startswith("JOINT "):
        l = l[: len(l) - len(s)] + s.split()[0] + f" Bone{k:02d}"
        k += 1
    renamed.append(l)
write("bvh_unknown_joints.bvh", "\n".join(renamed) + "\n")
# Gzip: a valid stream of the 3-frame file, cut in the middle of the deflate data.
gz = gzip.compress(bvh_file().encode(), compresslevel=9, mtime=0)
write("bvh_gzip_cut.bvh.gz", gz[: len(gz) // 2])
write("empty.bvh", b"")
write("whitespace_only.bvh", " \n\t\n\n")

# --- Exp-map CSV (117 columns) and skeleton files -------------------------------------------
rows = gzip.decompress((ROOT / "data/cmu-expmap/walking/walking_1.txt.gz").read_bytes()).decode().splitlines()[:4]
write("expmap_ok.csv", "\n".join(rows) + "\n")                   # control (with the real skeleton)
r = [x.split(",") for x in rows]
write("expmap_missing_column.csv", "\n".join([rows[0], rows[1], ",".join(r[2][:-1]), rows[3]]) + "\n")
write("expmap_nan.csv", "\n".join([rows[0], ",".join(r[1][:10] + ["NaN"] + r[1][11:]), rows[2]]) + "\n")
write("expmap_unknown_width.csv", "\n".join(",".join(x + ["0", "0", "0"]) for x in r) + "\n")
skel = (ROOT / "data/cmu-expmap/skeleton_cmu38.txt").read_text().splitlines()
def edit_parent(lines, joint, parent):
    out = []
    for l in lines:
        t = l.split()
        if t and not t[0].startswith("#") and int(t[0]) == joint:
            t[1] = str(parent)
            l = " ".join(t)
        out.append(l)
    return "\n".join(out) + "\n"
# joint 2's parent becomes 5, whose chain runs back through 2: a cycle 2 -> 5 -> 4 -> 3 -> 2
write("bad_skeleton_cyclic_parents.txt", edit_parent(skel, 2, 5))
write("bad_skeleton_missing_parent.txt", edit_parent(skel, 7, 99))    # no joint 99
write("bad_skeleton_second_root.txt", edit_parent(skel, 12, -1))      # a second root

# --- DeepMimic JSON ------------------------------------------------------------------------
dm = (SHARED / "deepmimic-pybullet/humanoid3d_walk.txt").read_text().splitlines()
fl = [i for i, l in enumerate(dm) if l.lstrip().startswith("[") and l.count(",") > 10][:3]
def dm_file(edit):
    body = [dm[i].rstrip().rstrip(",") for i in fl]
    body = edit(body)
    return "{\n\"Loop\": \"wrap\",\n\"Frames\":\n[\n" + ",\n".join(body) + "\n]\n}\n"
def drop_last(row):
    inner = row.strip().strip("[]").split(",")
    return "[" + ",".join(inner[:-1]) + "]"
write("deepmimic_wrong_width.txt", dm_file(lambda b: [b[0], drop_last(b[1]), b[2]]))
def neg_time(row):
    inner = row.strip().strip("[]").split(",")
    return "[" + ",".join(["-0.033332"] + inner[1:]) + "]"
write("deepmimic_negative_duration.txt", dm_file(lambda b: [b[0], b[1], neg_time(b[2])]))
write("deepmimic_cut.txt", dm_file(lambda b: b)[:-40])           # JSON ends early
