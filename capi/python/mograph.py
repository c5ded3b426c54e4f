"""Python binding of the mograph runtime's C ABI (capi/include/mograph.h, ABI version 2).

One file, standard library only (ctypes): copy it next to your script, or put its folder on
``sys.path``. It loads the ``mograph-capi`` crate's shared library
(``cargo build --release -p mograph-capi`` writes ``target/release/libmograph_capi.so``):
from ``$MOGRAPH_LIB`` when set, else from this file's folder, else from the system's library
path.

    import mograph
    g = mograph.Graph.open("bn.mgb")
    start, end = g.pose(100), g.pose(5000)       # any 3 * g.joints floats, metres, Y up
    paths = g.complete(start, end, frames=151, k=5)
    motion = g.restore(paths[0], start, end, frames=151)
    motion.pose(0)                               # [(x, y, z), ...] of frame 0

Poses go in as any flat or nested sequence of numbers (lists, tuples, ``array.array``,
NumPy arrays of any float type). Results are ``array.array('f')``, flat and frame-major;
NumPy reads them without a copy: ``numpy.frombuffer(motion.positions, numpy.float32)
.reshape(motion.frames, motion.joints, 3)``.

Every failure the runtime reports is a ``MographError`` carrying its ``Status`` and the
runtime's own message. Checked by ``capi/tests/python.rs``: the golden queries give the same
answers here as in the C program, the C# binding, the WASM module and the firmware.
"""

import array
import ctypes
import ctypes.util
import enum
import operator
import os
import sys
from collections import namedtuple
from ctypes import POINTER, Structure, byref, c_char_p, c_float, c_int32, c_size_t, c_uint32, c_uint64, c_void_p

__all__ = [
    "ABI_VERSION",
    "MAX_SEGMENTS",
    "Status",
    "MographError",
    "Search",
    "CompletionOptions",
    "PredictionOptions",
    "RestoreOptions",
    "Path",
    "Match",
    "Take",
    "Motion",
    "Rotations",
    "Graph",
    "load_library",
    "version",
]

#: The C ABI this file was written for; a library of another version is refused.
ABI_VERSION = 3
#: Segments a path holds at most (jumps + 1).
MAX_SEGMENTS = 16


class Status(enum.IntEnum):
    """``MographStatus``: the result of every call that can fail."""

    OK = 0
    NULL_POINTER = 1
    MISALIGNED = 2
    BAD_LENGTH = 3
    OUT_OF_RANGE = 4
    BLOB_TOO_SHORT = 10
    BLOB_BAD_MAGIC = 11
    BLOB_VERSION = 12
    BLOB_HEADER = 13
    BLOB_CHECKSUM = 14
    BLOB_SCHEMA = 15
    BLOB_SECTIONS = 16
    BLOB_COUNT = 17
    BLOB_INVALID = 18
    ARENA_TOO_SMALL = 20
    OUTPUT_TOO_SMALL = 21
    BAD_POSE = 22
    BAD_OPTION = 23
    NO_INDEX = 24


class MographError(Exception):
    """A call the runtime refused: ``status`` says why, the message is the runtime's."""

    def __init__(self, status, what):
        self.status = Status(status) if status in Status._value2member_map_ else status
        message = _lib().mograph_error_message(int(status)).decode("utf-8", "replace")
        super().__init__("%s: %s (status %d)" % (what, message, int(status)))


# --- The C structs, field for field (every field 4 bytes, no padding). ---


class _Fields(Structure):
    """A C struct whose repr lists its fields and whose copy is a plain value."""

    def __repr__(self):
        body = ", ".join("%s=%r" % (n, getattr(self, n)) for n, _ in self._fields_)
        return "%s(%s)" % (type(self).__name__, body)

    def replace(self, **changes):
        """A copy with some fields changed; an unknown name is a ``TypeError``."""
        out = type(self).from_buffer_copy(self)
        names = {n for n, _ in self._fields_}
        for name, value in changes.items():
            if name not in names:
                raise TypeError(
                    "%s has no field %r (fields: %s)" % (type(self).__name__, name, ", ".join(sorted(names)))
                )
            if dict(self._fields_)[name] is c_uint32:
                value = _u32(value, "%s.%s" % (type(self).__name__, name), Status.BAD_OPTION)
            setattr(out, name, value)
        return out


class Search(_Fields):
    """``MographSearch``: how candidates are searched (``mode`` 0 exact, 1 hashed)."""

    _fields_ = [("mode", c_uint32), ("probes", c_uint32), ("rerank", c_uint32)]

    @classmethod
    def exact(cls):
        return cls(0, 0, 0)

    @classmethod
    def hashed(cls, probes, rerank):
        return cls.exact().replace(mode=1, probes=probes, rerank=rerank)

    @classmethod
    def default(cls, **changes):
        """The runtime's default search (hashed), with ``changes`` applied."""
        s = cls()
        _check(_lib().mograph_search_default(byref(s)), "mograph_search_default")
        return s.replace(**changes)


class CompletionOptions(_Fields):
    """``MographCompletionOptions``; start from ``CompletionOptions.default(...)``."""

    _fields_ = [
        ("max_jumps", c_uint32),
        ("beam", c_uint32),
        ("start_candidates", c_uint32),
        ("end_candidates", c_uint32),
        ("candidate_pool", c_uint32),
        ("search", Search),
        ("speed_tolerance", c_float),
        ("min_segment", c_uint32),
        ("max_overlap", c_float),
        ("duration_weight", c_float),
        ("finished", c_uint32),
        ("slide_weight", c_float),
        ("placement_weight", c_float),
    ]

    @classmethod
    def default(cls, **changes):
        """The runtime's defaults, with ``changes`` applied (``max_jumps=4``, ...)."""
        o = cls()
        _check(_lib().mograph_completion_options_default(byref(o)), "mograph_completion_options_default")
        return o.replace(**changes)


class PredictionOptions(_Fields):
    """``MographPredictionOptions``; start from ``PredictionOptions.default(...)``."""

    _fields_ = [
        ("max_jumps", c_uint32),
        ("beam", c_uint32),
        ("start_candidates", c_uint32),
        ("start_pool", c_uint32),
        ("search", Search),
        ("alpha", c_float),
        ("min_segment", c_uint32),
        ("max_overlap", c_float),
        ("finished", c_uint32),
        ("spread_pool", c_uint32),
    ]

    @classmethod
    def default(cls, **changes):
        """The runtime's defaults, with ``changes`` applied."""
        o = cls()
        _check(_lib().mograph_prediction_options_default(byref(o)), "mograph_prediction_options_default")
        return o.replace(**changes)


class RestoreOptions(_Fields):
    """``MographRestoreOptions``; start from ``RestoreOptions.default(...)``."""

    _fields_ = [
        ("blend", c_uint32),
        ("smooth_sigma", c_float),
        ("smooth_radius", c_uint32),
        ("transition", c_uint32),
        ("foot_lock", c_uint32),
        ("contact_height", c_float),
        ("contact_speed", c_float),
        ("lock_blend", c_uint32),
        ("lock_radius", c_float),
        ("foot_lock_rotations", c_uint32),
        ("knee_rate", c_float),
        ("place_end", c_uint32),
    ]

    @classmethod
    def default(cls, **changes):
        """The runtime's defaults, with ``changes`` applied (``place_end=1``, ...)."""
        o = cls()
        _check(_lib().mograph_restore_options_default(byref(o)), "mograph_restore_options_default")
        return o.replace(**changes)


class _Sequence(Structure):
    _fields_ = [("first_frame", c_uint32), ("frames", c_uint32), ("first_node", c_uint32), ("nodes", c_uint32)]


class _Match(Structure):
    _fields_ = [("frame", c_uint32), ("distance", c_float)]


class _Segment(Structure):
    _fields_ = [("first", c_uint32), ("last", c_uint32)]


class _Path(Structure):
    _fields_ = [("segments", _Segment * MAX_SEGMENTS), ("count", c_uint32), ("cost", c_float)]


# --- Results as Python values. ---

#: One pose-search match: a global database frame and its aligned RMS joint distance (m).
Match = namedtuple("Match", "frame distance")
#: One take of the database: its frames and graph nodes.
Take = namedtuple("Take", "first_frame frames first_node nodes")


class Path:
    """A path a completion or prediction found: database frame runs played one after another,
    with a jump between each. Pass it to ``Graph.restore``."""

    __slots__ = ("_c",)

    def __init__(self, c_path):
        self._c = c_path

    @property
    def segments(self):
        """``[(first, last), ...]``: inclusive runs of global database frames."""
        return [(s.first, s.last) for s in self._c.segments[: self._c.count]]

    @property
    def cost(self):
        """The search's total cost (lower is better)."""
        return self._c.cost

    @property
    def jumps(self):
        return max(self._c.count - 1, 0)

    @property
    def natural_frames(self):
        """Database frames the path plays at their recorded speed."""
        return sum(last - first + 1 for first, last in self.segments)

    def __repr__(self):
        return "Path(segments=%r, cost=%r)" % (self.segments, self.cost)


class Motion:
    """Restored joint positions: ``frames`` frames of ``joints`` joints, x y z each (metres,
    Y up), in ``positions`` (``array.array('f')``, frame-major)."""

    __slots__ = ("positions", "frames", "joints")

    def __init__(self, positions, frames, joints):
        self.positions, self.frames, self.joints = positions, frames, joints

    def pose(self, frame):
        """Frame ``frame`` as ``[(x, y, z), ...]``, one per joint."""
        if not 0 <= frame < self.frames:
            raise IndexError("frame %d of %d" % (frame, self.frames))
        p = self.positions[3 * self.joints * frame : 3 * self.joints * (frame + 1)]
        return [tuple(p[3 * j : 3 * j + 3]) for j in range(self.joints)]

    def __repr__(self):
        return "Motion(%d frames, %d joints)" % (self.frames, self.joints)


class Rotations:
    """Restored local joint rotations of the source skeleton: per frame ``4 * source_joints``
    floats ``w, x, y, z`` in ``quaternions``, and ``3 * translation_slots`` floats (the root's
    translation, then the animated joints' local ones) in ``translations``."""

    __slots__ = ("quaternions", "translations", "frames", "joints", "slots")

    def __init__(self, quaternions, translations, frames, joints, slots):
        self.quaternions, self.translations = quaternions, translations
        self.frames, self.joints, self.slots = frames, joints, slots

    def __repr__(self):
        return "Rotations(%d frames, %d joints, %d translation slots)" % (self.frames, self.joints, self.slots)


# --- The library. ---

_library = None


def _library_candidates():
    env = os.environ.get("MOGRAPH_LIB")
    if env:
        return [env]
    here = os.path.dirname(os.path.abspath(__file__))
    names = {"win32": ["mograph_capi.dll"], "darwin": ["libmograph_capi.dylib"]}.get(
        sys.platform, ["libmograph_capi.so"]
    )
    out = [os.path.join(here, n) for n in names]
    found = ctypes.util.find_library("mograph_capi")
    if found:
        out.append(found)
    return out


def _declare(lib):
    h = c_void_p
    f = POINTER(c_float)
    u8 = c_void_p  # arenas: any aligned memory
    sigs = {
        "mograph_error_message": (c_char_p, [c_int32]),
        "mograph_abi_version": (c_uint32, []),
        "mograph_version": (c_char_p, []),
        "mograph_blob_size": (c_size_t, []),
        "mograph_blob_align": (c_size_t, []),
        "mograph_blob_open": (c_int32, [c_void_p, c_size_t, c_void_p, c_size_t, POINTER(c_void_p)]),
        "mograph_blob_joints": (c_uint32, [h]),
        "mograph_blob_frames": (c_uint32, [h]),
        "mograph_blob_nodes": (c_uint32, [h]),
        "mograph_blob_fps": (c_float, [h]),
        "mograph_blob_floor_height": (c_float, [h]),
        "mograph_blob_sequences": (c_uint32, [h]),
        "mograph_blob_sequence": (c_int32, [h, c_uint32, POINTER(_Sequence)]),
        "mograph_blob_parents": (c_int32, [h, POINTER(c_int32), c_size_t]),
        "mograph_blob_pose": (c_int32, [h, c_uint32, f, c_size_t]),
        "mograph_search_default": (c_int32, [POINTER(Search)]),
        "mograph_pose_search_arena_bytes": (c_size_t, [POINTER(Search)]),
        "mograph_pose_search": (
            c_int32,
            [h, f, c_size_t, POINTER(Search), u8, c_size_t, POINTER(_Match), c_size_t, POINTER(c_size_t)],
        ),
        "mograph_completion_options_default": (c_int32, [POINTER(CompletionOptions)]),
        "mograph_completion_arena_bytes": (c_size_t, [h, POINTER(CompletionOptions)]),
        "mograph_complete": (
            c_int32,
            [
                h,
                f,
                f,
                c_size_t,
                c_uint32,
                POINTER(CompletionOptions),
                u8,
                c_size_t,
                POINTER(_Path),
                c_size_t,
                POINTER(c_size_t),
            ],
        ),
        "mograph_prediction_options_default": (c_int32, [POINTER(PredictionOptions)]),
        "mograph_prediction_arena_bytes": (c_size_t, [POINTER(PredictionOptions)]),
        "mograph_prediction_cache_bytes": (c_size_t, [h, POINTER(PredictionOptions), c_size_t]),
        "mograph_predict": (
            c_int32,
            [
                h,
                f,
                c_size_t,
                c_uint32,
                POINTER(PredictionOptions),
                u8,
                c_size_t,
                POINTER(_Path),
                c_size_t,
                POINTER(c_size_t),
            ],
        ),
        "mograph_restore_options_default": (c_int32, [POINTER(RestoreOptions)]),
        "mograph_restore_arena_bytes": (c_size_t, [h, POINTER(_Path), c_uint32]),
        "mograph_restore": (
            c_int32,
            [h, POINTER(_Path), f, f, c_size_t, POINTER(RestoreOptions), u8, c_size_t, f, c_size_t],
        ),
        "mograph_blob_source_joints": (c_uint32, [h]),
        "mograph_blob_translation_slots": (c_uint32, [h]),
        "mograph_blob_source_skeleton": (c_int32, [h, POINTER(c_int32), c_size_t, f, c_size_t]),
        "mograph_blob_rest_offsets": (c_int32, [h, c_uint32, f, c_size_t]),
        "mograph_rotation_restore_arena_bytes": (c_size_t, [h, POINTER(_Path), c_uint32]),
        "mograph_restore_rotations": (
            c_int32,
            [
                h,
                POINTER(_Path),
                f,
                f,
                c_size_t,
                f,
                f,
                c_size_t,
                POINTER(RestoreOptions),
                u8,
                c_size_t,
                f,
                c_size_t,
                f,
                c_size_t,
            ],
        ),
        "mograph_source_pose": (c_int32, [h, f, c_size_t, f, c_size_t, c_uint32, f, c_size_t]),
        "mograph_blob_frame_rotations": (c_int32, [h, c_uint32, f, c_size_t, f, c_size_t]),
    }
    for name, (restype, argtypes) in sigs.items():
        fn = getattr(lib, name)
        fn.restype, fn.argtypes = restype, argtypes


def load_library(path=None):
    """Load (once) and return the native library: ``path``, else ``$MOGRAPH_LIB``, else this
    file's folder, else the system's library path. Refuses a library of another ABI."""
    global _library
    if _library is not None and path is None:
        return _library
    tried = [path] if path else _library_candidates()
    errors = []
    for candidate in tried:
        try:
            lib = ctypes.CDLL(candidate)
        except OSError as e:
            errors.append("%s (%s)" % (candidate, e))
            continue
        _declare(lib)
        if lib.mograph_abi_version() != ABI_VERSION:
            raise ImportError(
                "%s has C ABI version %d, this binding was written for %d: use the library and "
                "binding of one release" % (candidate, lib.mograph_abi_version(), ABI_VERSION)
            )
        _library = lib
        return lib
    raise ImportError(
        "cannot load the mograph library; build it with `cargo build --release -p mograph-capi` "
        "and set MOGRAPH_LIB to target/release/libmograph_capi.so. Tried: " + "; ".join(errors)
    )


_lib = load_library


def version():
    """The runtime's version string."""
    return _lib().mograph_version().decode()


def _check(status, what):
    if status != Status.OK:
        raise MographError(status, what)


def _u32(value, what, status):
    """``value`` as a C ``uint32_t``. ctypes keeps only the low 32 bits of a wider int (frame
    ``2**32`` would read frame 0) and turns -1 into 4294967295, so anything outside
    ``0..2**32-1`` is refused here with ``status``, naming ``what``."""
    v = operator.index(value)  # a float is a TypeError, as ctypes itself would raise
    if not 0 <= v <= 0xFFFFFFFF:
        raise MographError(status, "%s = %d does not fit a uint32_t" % (what, v))
    return v


def _aligned_bytes(n):
    """``n`` bytes of zeroed memory aligned to 8 (ctypes arrays of u64 are)."""
    return (c_uint64 * ((n + 7) // 8))()


def _flatten(values, out):
    for v in values:
        if isinstance(v, (int, float)):
            out.append(float(v))
        elif isinstance(v, (str, bytes)):
            raise TypeError("a string, %r" % (v,))
        elif hasattr(v, "__iter__"):
            _flatten(v, out)
        else:
            out.append(float(v))  # NumPy scalars and other number types
    return out


def _floats(values, what):
    """``values`` (any flat or nested numbers) as a ctypes float array and its length, or
    ``(None, 0)`` for ``None``. Float32 buffers are copied in one go."""
    if values is None:
        return None, 0
    if isinstance(values, (str, bytes, bytearray)):
        raise TypeError("%s: expected numbers (x, y, z per joint), got %s" % (what, type(values).__name__))
    try:
        view = memoryview(values)
    except TypeError:
        view = None
    if view is not None and view.format == "f" and view.c_contiguous:
        flat = view.cast("B")
        n = flat.nbytes // 4
        return (c_float * n).from_buffer_copy(flat), n
    try:
        flat = _flatten(values, [])
    except (TypeError, ValueError) as e:
        raise TypeError("%s: expected numbers (x, y, z per joint), %s" % (what, e)) from None
    return (c_float * len(flat))(*flat), len(flat)


def _float_out(n):
    """An ``array.array('f')`` of ``n`` zeros and a ctypes view writing into it."""
    a = array.array("f", bytes(4 * n))
    if n == 0:
        return a, None
    return a, (c_float * n).from_buffer(a)


class Graph:
    """An opened blob (``.mgb``) with the runtime's queries as methods.

    The blob is copied once into memory this object owns (the runtime borrows it and never
    copies); one arena grows to the largest query asked so far. A ``Graph`` is not safe to
    query from several threads at once (the arena is shared); open one per thread."""

    def __init__(self, blob):
        lib = _lib()
        # One copy, into memory this object owns (the runtime reads a blob at any address).
        view = memoryview(blob).cast("B")
        self._blob_len = view.nbytes
        self._bytes = (ctypes.c_ubyte * view.nbytes).from_buffer_copy(view)
        size = lib.mograph_blob_size()
        self._handle_memory = _aligned_bytes(max(size, 2048))
        handle = c_void_p()
        _check(
            lib.mograph_blob_open(
                self._bytes, self._blob_len, self._handle_memory, ctypes.sizeof(self._handle_memory), byref(handle)
            ),
            "mograph_blob_open",
        )
        self._h = handle
        self._arena = _aligned_bytes(0)
        self._arena_len = 0

    @classmethod
    def open(cls, path_or_bytes):
        """Open a blob from a file path or from bytes."""
        if isinstance(path_or_bytes, (bytes, bytearray, memoryview)):
            return cls(path_or_bytes)
        with open(path_or_bytes, "rb") as f:
            return cls(f.read())

    # --- What the blob holds. ---

    @property
    def joints(self):
        """Joints of a pose (poses are ``3 * joints`` floats)."""
        return _lib().mograph_blob_joints(self._h)

    @property
    def frames(self):
        return _lib().mograph_blob_frames(self._h)

    @property
    def nodes(self):
        return _lib().mograph_blob_nodes(self._h)

    @property
    def fps(self):
        return _lib().mograph_blob_fps(self._h)

    @property
    def takes(self):
        return _lib().mograph_blob_sequences(self._h)

    @property
    def floor_height(self):
        """Height (m) every take's standing ankles were moved to; NaN with ``--keep-heights``."""
        return _lib().mograph_blob_floor_height(self._h)

    @property
    def blob_bytes(self):
        return self._blob_len

    @property
    def source_joints(self):
        """Joints of the source skeleton the rotations are on (0: built without rotations)."""
        return _lib().mograph_blob_source_joints(self._h)

    @property
    def translation_slots(self):
        return _lib().mograph_blob_translation_slots(self._h)

    def take(self, index):
        s = _Sequence()
        index = _u32(index, "take: index", Status.OUT_OF_RANGE)
        _check(_lib().mograph_blob_sequence(self._h, index, byref(s)), "mograph_blob_sequence")
        return Take(s.first_frame, s.frames, s.first_node, s.nodes)

    def parents(self):
        """Each joint's parent (-1 for the root)."""
        out = (c_int32 * self.joints)()
        _check(_lib().mograph_blob_parents(self._h, out, len(out)), "mograph_blob_parents")
        return list(out)

    def pose(self, frame):
        """Database frame ``frame`` as ``3 * joints`` floats."""
        frame = _u32(frame, "pose: frame", Status.OUT_OF_RANGE)
        a, view = _float_out(3 * self.joints)
        _check(_lib().mograph_blob_pose(self._h, frame, view, len(a)), "mograph_blob_pose")
        return a

    def source_parents(self):
        """Each source joint's parent (the rotations' skeleton)."""
        out = (c_int32 * self.source_joints)()
        _check(_lib().mograph_blob_source_skeleton(self._h, out, len(out), None, 0), "mograph_blob_source_skeleton")
        return list(out)

    def rest_offsets(self, frame):
        """Rest offsets (``3 * source_joints`` floats, m) of the take holding ``frame``: draw a
        rotation restore on its first segment's."""
        frame = _u32(frame, "rest_offsets: frame", Status.OUT_OF_RANGE)
        a, view = _float_out(3 * self.source_joints)
        _check(_lib().mograph_blob_rest_offsets(self._h, frame, view, len(a)), "mograph_blob_rest_offsets")
        return a

    def frame_rotations(self, frame):
        """Database frame ``frame`` as the source skeleton plays it: ``(rotations,
        translations)``, ``4 * source_joints`` and ``3 * translation_slots`` floats, what
        ``source_pose`` takes."""
        frame = _u32(frame, "frame_rotations: frame", Status.OUT_OF_RANGE)
        q, q_view = _float_out(4 * self.source_joints)
        t, t_view = _float_out(3 * self.translation_slots)
        _check(
            _lib().mograph_blob_frame_rotations(self._h, frame, q_view, len(q), t_view, len(t)),
            "mograph_blob_frame_rotations",
        )
        return q, t

    def source_pose(self, rotations, translations, frame=0):
        """A character's pose as the canonical query pose (``3 * joints`` floats) the searches
        take: forward kinematics of ``rotations`` (``4 * source_joints`` floats, local ``w, x,
        y, z``, the root's in the world) and ``translations`` (``3 * translation_slots``
        floats: the root's, then each animated joint's local one; metres, Y up) on the bone
        lengths of the take holding ``frame``. Pass the same rotations to
        ``restore_rotations`` as ``start_rotations``."""
        frame = _u32(frame, "source_pose: frame", Status.OUT_OF_RANGE)
        r, n_r = _floats(rotations, "rotations")
        t, n_t = _floats(translations, "translations")
        out, view = _float_out(3 * self.joints)
        _check(
            _lib().mograph_source_pose(self._h, r, n_r, t, n_t, frame, view, len(out)),
            "mograph_source_pose",
        )
        return out

    # --- Queries. ---

    def _grow_arena(self, need):
        # A size of 0 (options the runtime refuses) is passed on: the call says what is wrong.
        if need > self._arena_len:
            self._arena = _aligned_bytes(need)
            self._arena_len = need
        return self._arena

    def search_poses(self, pose, k=10, search=None):
        """The ``k`` database frames nearest ``pose`` (aligned), nearest first."""
        search = Search.default() if search is None else search
        p, n = _floats(pose, "pose")
        need = _lib().mograph_pose_search_arena_bytes(byref(search))
        out = (_Match * max(k, 0))()
        count = c_size_t()
        _check(
            _lib().mograph_pose_search(
                self._h, p, n, byref(search), self._grow_arena(need), need, out, len(out), byref(count)
            ),
            "mograph_pose_search",
        )
        return [Match(m.frame, m.distance) for m in out[: count.value]]

    def complete(self, start, end, frames, k=10, options=None):
        """Up to ``k`` diverse paths from ``start`` to ``end`` lasting ``frames`` frames, best
        first (fewer when the graph has no more that differ)."""
        options = CompletionOptions.default() if options is None else options
        frames = _u32(frames, "complete: frames", Status.BAD_OPTION)
        s, n = _floats(start, "start")
        e, n_end = _floats(end, "end")
        _same_length(s, n, e, n_end, "complete")
        need = _lib().mograph_completion_arena_bytes(self._h, byref(options))
        out = (_Path * max(k, 0))()
        found = c_size_t()
        _check(
            _lib().mograph_complete(
                self._h, s, e, n, frames, byref(options), self._grow_arena(need), need, out, len(out), byref(found)
            ),
            "mograph_complete",
        )
        return [Path(_Path.from_buffer_copy(p)) for p in out[: found.value]]

    def predict(self, history, horizon, k=10, options=None):
        """Up to ``k`` diverse futures of ``horizon`` frames after the observed poses
        ``history`` (whole poses, oldest first)."""
        options = PredictionOptions.default() if options is None else options
        horizon = _u32(horizon, "predict: horizon", Status.BAD_OPTION)
        h, n = _floats(history, "history")
        # The optional cache of sampled poses: the same answers, several times faster.
        need = _lib().mograph_prediction_arena_bytes(byref(options))
        if need:
            need += _lib().mograph_prediction_cache_bytes(self._h, byref(options), max(k, 0))
        out = (_Path * max(k, 0))()
        found = c_size_t()
        _check(
            _lib().mograph_predict(
                self._h, h, n, horizon, byref(options), self._grow_arena(need), need, out, len(out), byref(found)
            ),
            "mograph_predict",
        )
        return [Path(_Path.from_buffer_copy(p)) for p in out[: found.value]]

    def restore(self, path, start, end, frames, options=None):
        """The joint positions of ``path``: ``frames`` frames from ``start`` to ``end`` (a
        completion), or from the last observed pose with ``end=None`` into ``horizon + 1``
        frames (a prediction)."""
        c_path = _c_path(path)
        frames = _restore_frames(frames, "restore")
        options = RestoreOptions.default() if options is None else options
        s, n = _floats(start, "start")
        e, n_end = _floats(end, "end")
        _same_length(s, n, e, n_end, "restore")
        positions, view = _float_out(frames * 3 * self.joints)
        need = _lib().mograph_restore_arena_bytes(self._h, byref(c_path), frames)
        _check(
            _lib().mograph_restore(
                self._h, byref(c_path), s, e, n, byref(options), self._grow_arena(need), need, view, len(positions)
            ),
            "mograph_restore",
        )
        return Motion(positions, frames, self.joints)

    def restore_rotations(self, path, start, end, frames, start_rotations=None, end_rotations=None, options=None):
        """The same restore as local joint rotations on the source skeleton (a blob built with
        rotations). ``start_rotations`` and ``end_rotations`` (``4 * source_joints`` floats
        each, optional) are the rotations the motion starts and ends from."""
        joints, slots = self.source_joints, self.translation_slots
        if joints == 0:
            raise MographError(
                Status.BAD_OPTION, "restore_rotations: the graph has no rotations (build it with --rotations)"
            )
        c_path = _c_path(path)
        options = RestoreOptions.default() if options is None else options
        s, n = _floats(start, "start")
        e, n_end = _floats(end, "end")
        _same_length(s, n, e, n_end, "restore_rotations")
        sr, n_sr = _floats(start_rotations, "start_rotations")
        er, n_er = _floats(end_rotations, "end_rotations")
        if sr is not None and er is not None and n_sr != n_er:
            raise MographError(Status.BAD_LENGTH, "restore_rotations: start and end rotations differ in length")
        frames = _restore_frames(frames, "restore_rotations")
        quaternions, q_view = _float_out(frames * 4 * joints)
        translations, t_view = _float_out(frames * 3 * slots)
        need = _lib().mograph_rotation_restore_arena_bytes(self._h, byref(c_path), frames)
        _check(
            _lib().mograph_restore_rotations(
                self._h,
                byref(c_path),
                s,
                e,
                n,
                sr,
                er,
                n_sr if sr is not None else n_er,
                byref(options),
                self._grow_arena(need),
                need,
                q_view,
                len(quaternions),
                t_view,
                len(translations),
            ),
            "mograph_restore_rotations",
        )
        return Rotations(quaternions, translations, frames, joints, slots)

    def __repr__(self):
        return "Graph(%d frames, %d joints, %d nodes, %d takes, %g fps)" % (
            self.frames,
            self.joints,
            self.nodes,
            self.takes,
            self.fps,
        )


def _same_length(start, n_start, end, n_end, what):
    """The runtime reads as many floats at ``end`` as ``start`` has: a shorter end pose
    would be read past its end."""
    if start is not None and end is not None and n_start != n_end:
        raise MographError(Status.BAD_POSE, "%s: start has %d floats, end %d" % (what, n_start, n_end))


def _restore_frames(frames, what):
    """A restore's frame count, checked before its output is allocated: at least the two
    the runtime needs (0 used to reach it as a NULL output), at most what a ``uint32_t``
    holds."""
    frames = _u32(frames, what + ": frames", Status.BAD_OPTION)
    if frames < 2:
        raise MographError(Status.OUTPUT_TOO_SMALL, "%s: frames = %d, a restore needs at least 2" % (what, frames))
    return frames


def _c_path(path):
    if not isinstance(path, Path):
        raise TypeError("expected a Path from Graph.complete or Graph.predict, got %s" % type(path).__name__)
    return path._c
