"""Test of the Python binding capi/python/mograph.py, the twin of tests/c/test.c and
tests/csharp/GoldenTest.cs: loads the golden blob, runs the golden queries through
mograph.Graph and checks them against the golden answers, then the error paths. Run by
capi/tests/python.rs:

    MOGRAPH_LIB=.../libmograph_capi.so python3 golden_test.py BLOB QUERIES

QUERIES is the golden file flattened to tokens by capi/tests/common/mod.rs. Prints PASS and
exits 0 when everything agrees.
"""

import array
import ctypes
import math
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "python"))
import mograph  # noqa: E402
from mograph import MographError, Status  # noqa: E402

failures = 0
worst = {"distance": 0.0, "cost": 0.0, "position": 0.0, "rotation": 0.0}
tol = {}


def check(ok, what):
    global failures
    if not ok:
        print("FAIL: " + what, file=sys.stderr)
        failures += 1


class Tokens:
    def __init__(self, text):
        self.words = text.split()
        self.at = 0

    def word(self):
        self.at += 1
        return self.words[self.at - 1]

    def expect(self, w):
        got = self.word()
        if got != w:
            raise ValueError("expected %r in the query file, got %r" % (w, got))

    def u(self):
        return int(self.word())

    def f(self):
        return float(self.word())

    def floats(self, n):
        return [self.f() for _ in range(n)]

    def search(self):
        return mograph.Search(self.u(), self.u(), self.u())

    def restore(self):
        self.expect("restore")
        names = [
            "blend",
            "smooth_sigma",
            "smooth_radius",
            "transition",
            "foot_lock",
            "contact_height",
            "contact_speed",
            "lock_blend",
            "lock_radius",
            "knee_rate",
            "place_end",
            "foot_lock_rotations",
        ]
        fields = {
            n: (
                self.f()
                if n in ("smooth_sigma", "contact_height", "contact_speed", "lock_radius", "knee_rate")
                else self.u()
            )
            for n in names
        }
        return mograph.RestoreOptions.default(**fields)


def throws(fn):
    """The status of the MographError ``fn`` raises, or OK when it returns."""
    try:
        fn()
    except MographError as e:
        return e.status
    return Status.OK


def f32(x):
    return ctypes.c_float(x).value


def check_paths(t, name, g, paths, start, end, r):
    t.expect("paths")
    want = t.u()
    check(len(paths) == want, "%s: %d paths, expected %d" % (name, len(paths), want))
    for i in range(want):
        count, cost = t.u(), t.f()
        segments = [(t.u(), t.u()) for _ in range(count)]
        if i >= len(paths):
            continue
        check(
            paths[i].segments == segments,
            "%s: path %d segments %r, expected %r" % (name, i, paths[i].segments, segments),
        )
        d = abs(paths[i].cost - cost) / max(1.0, abs(cost))
        worst["cost"] = max(worst["cost"], d)
        check(d <= tol["cost"], "%s: path %d cost %r, expected %r" % (name, i, paths[i].cost, cost))
    t.expect("restored")
    frames = t.u()
    t.u()  # the restore's arena bytes: Graph sizes its arena itself
    samples = t.u()
    if not paths:
        check(samples == 0, name + ": no path to restore")
        compare_rotations(t, name, g, None, start, end, r)
        return
    motion = g.restore(paths[0], start, end, frames, r)
    check(motion.frames == frames and len(motion.positions) == frames * 3 * g.joints, name + ": restored shape")
    n = 3 * g.joints
    for _ in range(samples):
        f = t.u()
        want_pose = t.floats(n)
        got = motion.positions[f * n : (f + 1) * n]
        d = max(abs(a - b) for a, b in zip(got, want_pose))
        worst["position"] = max(worst["position"], d)
        check(d <= tol["position"], "%s: restored frame %d off by %g" % (name, f, d))
    # The nested form of a pose is read the same as the flat one.
    nested = [tuple(start[3 * j : 3 * j + 3]) for j in range(g.joints)]
    again = g.restore(paths[0], nested, end, frames, r)
    check(again.positions == motion.positions, name + ": a nested start pose restores the same motion")
    compare_rotations(t, name, g, paths[0], start, end, r)
    # Too few frames is the runtime's own status (0 used to reach it as a NULL output).
    # An end pose shorter than the start would be read past its end.
    short_end = list(end)[:-3] if end is not None else None
    if short_end is not None:
        check(throws(lambda: g.restore(paths[0], start, short_end, frames, r)) == Status.BAD_POSE, "a short end pose")
        if g.source_joints > 0:
            bad = throws(lambda: g.restore_rotations(paths[0], start, short_end, frames))
            check(bad == Status.BAD_POSE, "a short end pose for the rotations")
    too_few, unfit = Status.OUTPUT_TOO_SMALL, Status.BAD_OPTION
    for bad, status in [(0, too_few), (1, too_few), (-1, unfit), (2**32 + frames, unfit)]:
        check(throws(lambda: g.restore(paths[0], start, end, bad, r)) == status, "restore %d frames" % bad)
    if g.source_joints > 0:
        no_frames = throws(lambda: g.restore_rotations(paths[0], start, end, 0))
        check(no_frames == too_few, "a rotation restore of 0 frames")


def compare_rotations(t, name, g, path, start, end, r):
    """The best path's rotations against the golden samples: rotations within the file's
    rotation tolerance, translations within its position tolerance."""
    t.expect("rotated")
    frames = t.u()
    t.u()  # the rotation restore's arena bytes: Graph sizes its arena itself
    joints, slots, samples = t.u(), t.u(), t.u()
    if path is None:
        check(samples == 0, name + ": no path to restore")
        return
    check((joints, slots) == (g.source_joints, g.translation_slots), name + ": rotation shapes")
    rot = g.restore_rotations(path, start, end, frames, options=r)
    for _ in range(samples):
        f = t.u()
        want_t, want_q = t.floats(3 * slots), t.floats(4 * joints)
        got_t = rot.translations[f * 3 * slots : (f + 1) * 3 * slots]
        got_q = rot.quaternions[f * 4 * joints : (f + 1) * 4 * joints]
        dt = max(abs(a - b) for a, b in zip(got_t, want_t))
        dq = max(abs(a - b) for a, b in zip(got_q, want_q))
        worst["position"] = max(worst["position"], dt)
        worst["rotation"] = max(worst["rotation"], dq)
        check(dt <= tol["position"], "%s: rotated frame %d translations off by %g" % (name, f, dt))
        check(dq <= tol["rotation"], "%s: rotated frame %d rotations off by %g" % (name, f, dq))


def run_search(t, g):
    name = t.word()
    s = t.search()
    results = t.u()
    t.expect("pose")
    pose = t.floats(3 * g.joints)
    t.expect("arena_bytes")
    t.u()
    found = g.search_poses(pose, results, s)
    t.expect("matches")
    want = t.u()
    check(len(found) == want, "%s: %d matches, expected %d" % (name, len(found), want))
    for i in range(want):
        frame, dist = t.u(), t.f()
        if i >= len(found):
            continue
        check(found[i].frame == frame, "%s: match %d frame %d, expected %d" % (name, i, found[i].frame, frame))
        d = abs(found[i].distance - dist)
        worst["distance"] = max(worst["distance"], d)
        check(d <= tol["distance"], "%s: match %d distance off by %g" % (name, i, d))
    # A float32 buffer (what NumPy's float32 arrays hand over) gives the same matches.
    check(g.search_poses(array.array("f", pose), results, s) == found, name + ": a float32 buffer pose")
    print("%s: %d matches, best frame %s" % (name, len(found), found[0].frame if found else "-"))


def run_completion(t, g):
    name = t.word()
    frames, k = t.u(), t.u()
    t.expect("options")
    o = mograph.CompletionOptions.default(
        max_jumps=t.u(),
        beam=t.u(),
        start_candidates=t.u(),
        end_candidates=t.u(),
        candidate_pool=t.u(),
        search=t.search(),
        speed_tolerance=t.f(),
        min_segment=t.u(),
        max_overlap=t.f(),
        duration_weight=t.f(),
        finished=t.u(),
        slide_weight=t.f(),
        placement_weight=t.f(),
    )
    r = t.restore()
    t.expect("start")
    start = t.floats(3 * g.joints)
    t.expect("end")
    end = t.floats(3 * g.joints)
    t.expect("arena_bytes")
    arena_bytes = t.u()

    # Error paths: each a MographError with the runtime's status, never a crash.
    check(
        throws(lambda: g.complete(start, end, frames, k, o.replace(max_jumps=99))) == Status.BAD_OPTION,
        name + ": 99 jumps",
    )
    check(throws(lambda: g.complete(start[:-3], end, frames, k, o)) == Status.BAD_POSE, name + ": short pose")
    check(throws(lambda: g.complete(start, end[:-3], frames, k, o)) == Status.BAD_POSE, name + ": short end pose")
    check(throws(lambda: g.complete(None, end, frames, k, o)) == Status.NULL_POINTER, name + ": no start pose")
    nan = list(start)
    nan[4] = float("nan")
    check(throws(lambda: g.complete(nan, end, frames, k, o)) == Status.BAD_POSE, name + ": NaN pose")
    for not_numbers in (["x"] * len(start), bytes(len(start))):
        try:
            g.complete(not_numbers, end, frames, k, o)
            check(False, name + ": a pose of strings or bytes")
        except TypeError:
            pass

    paths = g.complete(start, end, frames, k, o)
    print(
        "%s: %d paths, best cost %s, %d jumps, arena %d"
        % (name, len(paths), "%.6f" % paths[0].cost if paths else "-", paths[0].jumps if paths else 0, arena_bytes)
    )
    check_paths(t, name, g, paths, start, end, r)
    if paths and g.source_joints > 0:
        check_rotations(name, g, paths[0], start, end, frames, r)


def check_rotations(name, g, path, start, end, frames, r):
    """Beyond the golden values (compare_rotations): the call's shapes, and that what comes
    back is a playable animation."""
    rot = g.restore_rotations(path, start, end, frames, options=r)
    joints, slots = g.source_joints, g.translation_slots
    check(
        rot.frames == frames
        and len(rot.quaternions) == frames * 4 * joints
        and len(rot.translations) == frames * 3 * slots,
        name + ": rotation restore sizes",
    )
    q = rot.quaternions
    off = max(abs(math.sqrt(sum(q[i + c] ** 2 for c in range(4))) - 1) for i in range(0, len(q), 4))
    check(off < 1e-3, "%s: a rotation is not a unit quaternion (off by %g)" % (name, off))
    check(all(math.isfinite(x) for x in rot.translations), name + ": translations finite")
    check(
        throws(lambda: g.restore_rotations(path, start, end, frames, start_rotations=[0.0] * 5, options=r))
        != Status.OK,
        name + ": start rotations of the wrong length",
    )
    print("%s: rotations of %d source joints over %d frames, unit within %g" % (name, joints, frames, off))


def check_rotation_fk(g):
    """Forward kinematics of a rotation restore lands on the position restore. A path that
    starts on the start pose's own database frame starts both restores on that frame, so at
    frame 0 every canonical joint must lie on a source joint of the rotations' skeleton."""
    first = g.take(0).first_frame + 10
    start, end = g.pose(first), g.pose(g.take(2).first_frame + 30)
    paths = [p for p in g.complete(start, end, 121, 3) if p.segments[0][0] == first]
    check(bool(paths), "no completion starts on the start pose's own frame")
    if not paths:
        return
    motion = g.restore(paths[0], start, end, 121)
    rot = g.restore_rotations(paths[0], start, end, 121)
    parents, offsets = g.source_parents(), g.rest_offsets(first)

    def off_by(r):
        pos = fk(parents, offsets, r, 0)
        return max(
            min(math.dist(motion.positions[3 * j : 3 * j + 3], pos[3 * s : 3 * s + 3]) for s in range(len(parents)))
            for j in range(g.joints)
        )

    off = off_by(rot)
    check(off < 5e-4, "forward kinematics of the rotations lands %g m from the positions" % off)
    # Conjugated rotations (the other handedness of w, x, y, z) miss: the check can fail.
    q = array.array("f", rot.quaternions)
    for i in range(0, len(q), 4):
        q[i + 1], q[i + 2], q[i + 3] = -q[i + 1], -q[i + 2], -q[i + 3]
    wrong = off_by(mograph.Rotations(q, rot.translations, rot.frames, rot.joints, rot.slots))
    check(wrong > 0.01, "conjugated rotations land within %g m too" % wrong)
    print("forward kinematics of the rotations: within %g m of the positions (conjugated: %g m)" % (off, wrong))
    # The runtime's own FK (what a character's pose goes through to become a query): the
    # first restored frame's rotations give the start pose (later frames differ by the
    # positions' smoothing and foot lock, which the rotations do not have by default).
    n, slots, j = rot.joints, rot.slots, g.joints
    q, t = rot.quaternions[: 4 * n], rot.translations[: 3 * slots]
    p = g.source_pose(q, t, first)
    worst = max(math.dist(p[3 * c : 3 * c + 3], start[3 * c : 3 * c + 3]) for c in range(j))
    check(worst < 1e-3, "source_pose of the first restored rotations lands %g m from the start" % worst)
    # An engine's loop: a frame as the source skeleton plays it, turned into a query pose,
    # is the database's pose of that frame (to the blob's quantization), on every take.
    stored = 0.0
    for i in range(g.takes):
        f = g.take(i).first_frame + 7
        sq, st = g.frame_rotations(f)
        p = g.source_pose(sq, st, f)
        stored = max(stored, max(math.dist(p[3 * c : 3 * c + 3], g.pose(f)[3 * c : 3 * c + 3]) for c in range(j)))
    check(stored < 2e-3, "source_pose of stored frames lands %g m from their poses" % stored)
    check(throws(lambda: g.frame_rotations(g.frames)) == mograph.Status.OUT_OF_RANGE, "frame_rotations: frame")
    check(throws(lambda: g.source_pose(q[4:], t)) == mograph.Status.BAD_POSE, "source_pose: short rotations")
    check(throws(lambda: g.source_pose(q, t, g.frames + 5)) == mograph.Status.OUT_OF_RANGE, "source_pose: frame")
    print(
        "source_pose of the first restored rotations: within %g m of the start pose; of stored frames: %g m"
        % (worst, stored)
    )


def fk(parents, offsets, rot, frame):
    """Global joint positions of one frame (parents come before children)."""
    n = len(parents)
    pos = [0.0] * (3 * n)
    glob = [None] * n
    for j in range(n):
        local = list(rot.quaternions[4 * (frame * n + j) : 4 * (frame * n + j) + 4])
        p = parents[j]
        if p < 0:
            glob[j] = local
            pos[3 * j : 3 * j + 3] = rot.translations[3 * frame * rot.slots : 3 * frame * rot.slots + 3]
            continue
        check(p < j, "parent %d after joint %d" % (p, j))
        pr = glob[p]
        glob[j] = mul(pr, local)
        v = [0.0, offsets[3 * j], offsets[3 * j + 1], offsets[3 * j + 2]]
        w = mul(mul(pr, v), [pr[0], -pr[1], -pr[2], -pr[3]])
        for c in range(3):
            pos[3 * j + c] = pos[3 * p + c] + w[c + 1]
    return pos


def mul(a, b):
    """Hamilton product of w, x, y, z quaternions."""
    return [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]


def run_prediction(t, g):
    name = t.word()
    observed, horizon, k = t.u(), t.u(), t.u()
    t.expect("options")
    o = mograph.PredictionOptions.default(
        max_jumps=t.u(),
        beam=t.u(),
        start_candidates=t.u(),
        start_pool=t.u(),
        search=t.search(),
        alpha=t.f(),
        min_segment=t.u(),
        max_overlap=t.f(),
        finished=t.u(),
        spread_pool=t.u(),
    )
    r = t.restore()
    t.expect("history")
    n = 3 * g.joints
    history = t.floats(observed * n)
    t.expect("arena_bytes")
    t.u()
    paths = g.predict(history, horizon, k, o)
    print("%s: %d futures, best cost %s" % (name, len(paths), "%.6f" % paths[0].cost if paths else "-"))
    check(
        throws(lambda: g.predict(history[:-1], horizon, k, o)) == Status.BAD_LENGTH, name + ": a history of part points"
    )
    check(throws(lambda: g.predict(history[:-3], horizon, k, o)) == Status.BAD_POSE, name + ": a history of part poses")
    check_paths(t, name, g, paths, history[(observed - 1) * n :], None, r)


def main():
    if len(sys.argv) != 3:
        print("usage: golden_test.py BLOB QUERIES", file=sys.stderr)
        return 2
    with open(sys.argv[1], "rb") as f:
        blob = f.read()
    with open(sys.argv[2]) as f:
        t = Tokens(f.read())
    lib = mograph.load_library()
    print(
        "mograph %s, ABI %d, handle %d bytes" % (mograph.version(), lib.mograph_abi_version(), lib.mograph_blob_size())
    )
    check(lib.mograph_abi_version() == mograph.ABI_VERSION, "ABI version")

    # The structs as the header lays them out (the C test uses sizeof on the header itself).
    sizes = {
        mograph.Search: 12,
        mograph._Match: 8,
        mograph._Sequence: 16,
        mograph._Path: 136,
        mograph.CompletionOptions: 60,
        mograph.PredictionOptions: 48,
        mograph.RestoreOptions: 48,
    }
    for ty, size in sizes.items():
        check(ctypes.sizeof(ty) == size, "%s is %d bytes, expected %d" % (ty.__name__, ctypes.sizeof(ty), size))
    try:
        mograph.CompletionOptions.default(max_jump=2)
        check(False, "an option name with a typo")
    except TypeError as e:
        print("typo in an option: " + str(e).split(" (")[0])

    # A corrupted copy is refused with a blob status, never a crash.
    for off in [0, 9, 14, 18, 25, 100, len(blob) // 2, len(blob) - 1]:
        bad = bytearray(blob)
        bad[off] ^= 0x5A
        s = throws(lambda: mograph.Graph(bad))
        check(Status.BLOB_TOO_SHORT <= s <= Status.BLOB_INVALID, "corrupted byte %d gave %r" % (off, s))
        if off == 0:
            print("corrupted blob: %s" % _err(lambda: mograph.Graph(bad)))
    check(throws(lambda: mograph.Graph(blob[:10])) == Status.BLOB_TOO_SHORT, "truncated blob")

    g = mograph.Graph.open(blob)
    t.expect("joints")
    check(g.joints == t.u(), "joints")
    t.expect("floor")
    floor = t.f()
    if floor < 0:
        check(math.isnan(g.floor_height), "floor height, expected NaN")
    else:
        check(g.floor_height == f32(floor), "floor height %r, expected %r" % (g.floor_height, floor))
    print("blob: %d bytes, %r" % (g.blob_bytes, g))
    # The database's own frames read back, and an exact search for one finds it.
    take = g.take(0)
    pose = g.pose(take.first_frame + 5)
    me = g.search_poses(pose, 1, mograph.Search.exact())
    check(
        len(me) == 1 and me[0].frame == take.first_frame + 5 and me[0].distance < 1e-3,
        "an exact search for a database frame finds it",
    )
    check(g.parents()[0] == -1, "the root has no parent")
    check(throws(lambda: g.pose(g.frames)) == Status.OUT_OF_RANGE, "a frame past the end")
    check(throws(lambda: g.take(g.takes)) == Status.OUT_OF_RANGE, "a take past the end")
    # ctypes would pass only the low 32 bits: frame 2**32 used to read frame 0.
    check(throws(lambda: g.pose(2**32)) == Status.OUT_OF_RANGE, "frame 2**32 is not frame 0")
    check(throws(lambda: g.take(2**32)) == Status.OUT_OF_RANGE, "take 2**32 is not take 0")
    check(throws(lambda: g.pose(-1)) == Status.OUT_OF_RANGE, "a negative frame")
    check(
        throws(lambda: mograph.CompletionOptions.default(max_jumps=2**32 + 4)) == Status.BAD_OPTION,
        "max_jumps 2**32 + 4 is not 4",
    )
    check(throws(lambda: mograph.Search.hashed(2**32 + 3, 256)) == Status.BAD_OPTION, "probes 2**32 + 3 is not 3")
    check(
        throws(lambda: g.complete(pose, pose, 2**32 + 90, 1)) == Status.BAD_OPTION,
        "a completion of 2**32 + 90 frames is not one of 90",
    )
    check(throws(lambda: g.predict(pose, 2**32 + 30, 1)) == Status.BAD_OPTION, "horizon 2**32 + 30")
    t.expect("tolerance")
    tol["distance"], tol["cost"], tol["position"], tol["rotation"] = t.f(), t.f(), t.f(), t.f()
    while True:
        w = t.word()
        if w == "search":
            run_search(t, g)
        elif w == "completion":
            run_completion(t, g)
        elif w == "prediction":
            run_prediction(t, g)
        elif w == "end":
            break
        else:
            raise ValueError("unknown query %r" % w)
    if g.source_joints > 0:
        check_rotation_fk(g)
    print(
        "worst differences: distance %g, cost %g (relative), position %g m, rotation %g"
        % (worst["distance"], worst["cost"], worst["position"], worst["rotation"])
    )
    if failures:
        print("FAILED (%d checks)" % failures)
        return 1
    print("PASS")
    return 0


def _err(fn):
    try:
        fn()
    except MographError as e:
        return e
    return None


if __name__ == "__main__":
    sys.exit(main())
