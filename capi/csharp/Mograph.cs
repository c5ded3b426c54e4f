// C# binding of the mograph runtime's C ABI (capi/include/mograph.h, ABI version 2), for
// Unity and any .NET or Mono host. One file, no unsafe code, no dependencies.
//
// Native library: the `mograph-capi` crate's cdylib (`libmograph_capi.so`,
// `mograph_capi.dll`, `libmograph_capi.dylib`). In Unity put it under Assets/Plugins for
// each platform; on iOS (a static library) define MOGRAPH_STATIC so the calls bind to
// "__Internal".
//
// Two layers:
// - `Mograph.Native`: the C functions and structs one to one (blittable where C is, the
//   same field order and sizes; `capi/tests/csharp.rs` checks them against the header).
// - `Mograph.Graph`: an opened blob with the queries as methods. It pins the blob bytes for
//   its lifetime (the runtime borrows them, it never copies), keeps one arena that grows to
//   the largest query asked so far, and turns every status other than OK into a
//   `MographException` carrying the runtime's own message.
//
// Poses are flat float arrays: x, y, z per joint (metres, Y up), `Graph.Joints` joints.
// Checked by capi/tests/csharp.rs: compiled with mcs and run under mono on the golden
// queries, the same answers as the C program, the WASM module and the firmware.

using System;
using System.Runtime.InteropServices;

namespace Mograph
{
    /// <summary>Status of every call that can fail (MographStatus).</summary>
    public enum Status : int
    {
        Ok = 0,
        NullPointer = 1,
        Misaligned = 2,
        BadLength = 3,
        OutOfRange = 4,
        BlobTooShort = 10,
        BlobBadMagic = 11,
        BlobVersion = 12,
        BlobHeader = 13,
        BlobChecksum = 14,
        BlobSchema = 15,
        BlobSections = 16,
        BlobCount = 17,
        BlobInvalid = 18,
        ArenaTooSmall = 20,
        OutputTooSmall = 21,
        BadPose = 22,
        BadOption = 23,
        NoIndex = 24,
    }

    /// <summary>A call returned a status other than OK; Message is the runtime's text.</summary>
    public sealed class MographException : Exception
    {
        public readonly Status Status;

        public MographException(Status status, string what)
            : base(what + ": " + Native.Message(status) + " (status " + (int)status + ")")
        {
            Status = status;
        }
    }

    /// <summary>One take of the database (MographSequence).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct Take
    {
        public uint FirstFrame;
        public uint Frames;
        public uint FirstNode;
        public uint Nodes;
    }

    /// <summary>How candidates are searched (MographSearch): mode 0 exact, 1 hashed.</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct SearchMode
    {
        public uint Mode;
        public uint Probes;
        public uint Rerank;

        public static SearchMode Exact { get { return new SearchMode { Mode = 0 }; } }

        public static SearchMode Hashed(uint probes, uint rerank)
        {
            return new SearchMode { Mode = 1, Probes = probes, Rerank = rerank };
        }

        /// <summary>The runtime's default hashed search.</summary>
        public static SearchMode Default
        {
            get
            {
                SearchMode s;
                Native.Check(Native.mograph_search_default(out s), "mograph_search_default");
                return s;
            }
        }
    }

    /// <summary>One pose-search match (MographMatch).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct PoseMatch
    {
        /// <summary>Global database frame.</summary>
        public uint Frame;
        /// <summary>Aligned root-mean-square joint distance, metres.</summary>
        public float Distance;
    }

    /// <summary>A run of database frames [First, Last] of one take (MographSegment).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct Segment
    {
        public uint First;
        public uint Last;
    }

    /// <summary>
    /// A found path (MographPath, 136 bytes): segments played one after another, a jump
    /// between each. Pass it back to Graph.Restore as it is. Blittable (the segments are 16
    /// fields, as C# has no fixed-size array of structs without `unsafe`), so arrays of it
    /// go to the library pinned, not copied.
    /// </summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct MotionPath
    {
        public const int MaxSegments = 16;

        private Segment s0;
        private Segment s1;
        private Segment s2;
        private Segment s3;
        private Segment s4;
        private Segment s5;
        private Segment s6;
        private Segment s7;
        private Segment s8;
        private Segment s9;
        private Segment s10;
        private Segment s11;
        private Segment s12;
        private Segment s13;
        private Segment s14;
        private Segment s15;

        /// <summary>Segments used (jumps + 1).</summary>
        public uint Count;
        /// <summary>Total cost of the path.</summary>
        public float Cost;

        public int Jumps { get { return Count > 0 ? (int)Count - 1 : 0; } }

        public Segment GetSegment(int i)
        {
            if (i < 0 || i >= Count) throw new ArgumentOutOfRangeException("i");
            switch (i)
            {
                case 0: return s0;
                case 1: return s1;
                case 2: return s2;
                case 3: return s3;
                case 4: return s4;
                case 5: return s5;
                case 6: return s6;
                case 7: return s7;
                case 8: return s8;
                case 9: return s9;
                case 10: return s10;
                case 11: return s11;
                case 12: return s12;
                case 13: return s13;
                case 14: return s14;
                case 15: return s15;
                default: throw new ArgumentOutOfRangeException("i");
            }
        }

        /// <summary>Database frames played before retiming.</summary>
        public uint NaturalFrames
        {
            get
            {
                uint n = 0;
                for (int i = 0; i < Count; i++)
                {
                    Segment s = GetSegment(i);
                    n += s.Last - s.First + 1;
                }
                return n;
            }
        }

        /// <summary>Room for `k` results, for the Graph calls that write into your arrays.</summary>
        public static MotionPath[] NewArray(int k)
        {
            return new MotionPath[Math.Max(k, 0)];
        }
    }

    /// <summary>Options of a completion (MographCompletionOptions, 60 bytes).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct CompletionOptions
    {
        public uint MaxJumps;
        public uint Beam;
        public uint StartCandidates;
        public uint EndCandidates;
        public uint CandidatePool;
        public SearchMode Search;
        public float SpeedTolerance;
        public uint MinSegment;
        public float MaxOverlap;
        public float DurationWeight;
        public uint Finished;
        public float SlideWeight;
        public float PlacementWeight;

        /// <summary>The runtime's defaults (the paper's values): start from these.</summary>
        public static CompletionOptions Default
        {
            get
            {
                CompletionOptions o;
                Native.Check(Native.mograph_completion_options_default(out o),
                    "mograph_completion_options_default");
                return o;
            }
        }
    }

    /// <summary>Options of a prediction (MographPredictionOptions, 48 bytes).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct PredictionOptions
    {
        public uint MaxJumps;
        public uint Beam;
        public uint StartCandidates;
        public uint StartPool;
        public SearchMode Search;
        public float Alpha;
        public uint MinSegment;
        public float MaxOverlap;
        public uint Finished;
        public uint SpreadPool;

        public static PredictionOptions Default
        {
            get
            {
                PredictionOptions o;
                Native.Check(Native.mograph_prediction_options_default(out o),
                    "mograph_prediction_options_default");
                return o;
            }
        }
    }

    /// <summary>Options of a restore (MographRestoreOptions, 48 bytes).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct RestoreOptions
    {
        public uint Blend;
        public float SmoothSigma;
        public uint SmoothRadius;
        /// <summary>0 the blob's network when it has one, 1 the network, 2 the blend.</summary>
        public uint Transition;
        public uint FootLock;
        public float ContactHeight;
        public float ContactSpeed;
        public uint LockBlend;
        public float LockRadius;
        public uint FootLockRotations;
        /// <summary>rad/s; float.PositiveInfinity for no limit.</summary>
        public float KneeRate;
        public uint PlaceEnd;

        public static RestoreOptions Default
        {
            get
            {
                RestoreOptions o;
                Native.Check(Native.mograph_restore_options_default(out o),
                    "mograph_restore_options_default");
                return o;
            }
        }
    }

    /// <summary>A restore onto the source skeleton: rotations and translations per frame.</summary>
    public sealed class Rotations
    {
        /// <summary>Frames * SourceJoints quaternions, w, x, y, z (local rotations).</summary>
        public float[] Quaternions;
        /// <summary>Frames * slots points: the root's translation, then each animated joint's.</summary>
        public float[] Translations;
        public int Frames;
    }

    /// <summary>
    /// mograph is right-handed, Y up, metres; Unity is left-handed, Y up. Mirroring x gives
    /// the same motion in Unity's frame: positions and offsets (x, y, z) become (-x, y, z)
    /// and rotations (w, x, y, z) become (w, x, -y, -z), so `new Quaternion(x, -y, -z, w)`.
    /// Both work in place on the arrays the queries return. The C# test checks the pair:
    /// forward kinematics of the converted rotations and offsets lands every joint where
    /// the mirrored original does.
    /// </summary>
    public static class LeftHanded
    {
        /// <summary>x, y, z triples (positions, rest offsets, translations), in place.</summary>
        public static void Points(float[] xyz)
        {
            for (int i = 0; i + 2 < xyz.Length; i += 3) xyz[i] = -xyz[i];
        }

        /// <summary>w, x, y, z quaternions (RestoreRotations' output), in place.</summary>
        public static void Rotations(float[] wxyz)
        {
            for (int i = 0; i + 3 < wxyz.Length; i += 4)
            {
                wxyz[i + 2] = -wxyz[i + 2];
                wxyz[i + 3] = -wxyz[i + 3];
            }
        }
    }

    /// <summary>The C functions, one to one. Prefer Graph unless you manage memory yourself.</summary>
    public static class Native
    {
#if MOGRAPH_STATIC
        public const string Library = "__Internal";
#else
        public const string Library = "mograph_capi";
#endif
        /// <summary>The header's MOGRAPH_ABI_VERSION this binding was written for.</summary>
        public const uint AbiVersion = 3;

        [DllImport(Library)] public static extern IntPtr mograph_error_message(int code);
        [DllImport(Library)] public static extern uint mograph_abi_version();
        [DllImport(Library)] public static extern IntPtr mograph_version();
        [DllImport(Library)] public static extern UIntPtr mograph_blob_size();
        [DllImport(Library)] public static extern UIntPtr mograph_blob_align();
        [DllImport(Library)]
        public static extern Status mograph_blob_open(IntPtr bytes, UIntPtr len, IntPtr mem,
            UIntPtr memLen, out IntPtr handle);
        [DllImport(Library)] public static extern uint mograph_blob_joints(IntPtr h);
        [DllImport(Library)] public static extern uint mograph_blob_frames(IntPtr h);
        [DllImport(Library)] public static extern uint mograph_blob_nodes(IntPtr h);
        [DllImport(Library)] public static extern float mograph_blob_fps(IntPtr h);
        [DllImport(Library)] public static extern float mograph_blob_floor_height(IntPtr h);
        [DllImport(Library)] public static extern uint mograph_blob_sequences(IntPtr h);
        [DllImport(Library)]
        public static extern Status mograph_blob_sequence(IntPtr h, uint index, out Take seq);
        [DllImport(Library)]
        public static extern Status mograph_blob_parents(IntPtr h, [Out] int[] parents, UIntPtr cap);
        [DllImport(Library)]
        public static extern Status mograph_blob_pose(IntPtr h, uint frame, [Out] float[] pose,
            UIntPtr len);
        [DllImport(Library)] public static extern Status mograph_search_default(out SearchMode s);
        [DllImport(Library)]
        public static extern UIntPtr mograph_pose_search_arena_bytes(ref SearchMode s);
        [DllImport(Library)]
        public static extern Status mograph_pose_search(IntPtr h, float[] pose, UIntPtr poseLen,
            ref SearchMode s, [Out] byte[] arena, UIntPtr arenaLen, [Out] PoseMatch[] outMatches,
            UIntPtr cap, out UIntPtr count);
        [DllImport(Library)]
        public static extern Status mograph_completion_options_default(out CompletionOptions o);
        [DllImport(Library)]
        public static extern UIntPtr mograph_completion_arena_bytes(IntPtr h, ref CompletionOptions o);
        [DllImport(Library)]
        public static extern Status mograph_complete(IntPtr h, float[] start, float[] end,
            UIntPtr poseLen, uint frames, ref CompletionOptions o, [Out] byte[] arena,
            UIntPtr arenaLen, [In, Out] MotionPath[] paths, UIntPtr cap, out UIntPtr found);
        [DllImport(Library)]
        public static extern Status mograph_prediction_options_default(out PredictionOptions o);
        [DllImport(Library)]
        public static extern UIntPtr mograph_prediction_arena_bytes(ref PredictionOptions o);
        [DllImport(Library)]
        public static extern UIntPtr mograph_prediction_cache_bytes(IntPtr h,
            ref PredictionOptions o, UIntPtr k);
        [DllImport(Library)]
        public static extern Status mograph_predict(IntPtr h, float[] history, UIntPtr historyLen,
            uint horizon, ref PredictionOptions o, [Out] byte[] arena, UIntPtr arenaLen,
            [In, Out] MotionPath[] paths, UIntPtr cap, out UIntPtr found);
        [DllImport(Library)]
        public static extern Status mograph_restore_options_default(out RestoreOptions o);
        [DllImport(Library)]
        public static extern UIntPtr mograph_restore_arena_bytes(IntPtr h, ref MotionPath p, uint frames);
        [DllImport(Library)]
        public static extern Status mograph_restore(IntPtr h, ref MotionPath p, float[] start,
            float[] end, UIntPtr poseLen, ref RestoreOptions o, [Out] byte[] arena,
            UIntPtr arenaLen, [Out] float[] frames, UIntPtr framesLen);
        [DllImport(Library)] public static extern uint mograph_blob_source_joints(IntPtr h);
        [DllImport(Library)] public static extern uint mograph_blob_translation_slots(IntPtr h);
        [DllImport(Library)]
        public static extern Status mograph_blob_source_skeleton(IntPtr h, [Out] int[] parents,
            UIntPtr parentsCap, [Out] float[] offsets, UIntPtr offsetsCap);
        [DllImport(Library)]
        public static extern Status mograph_blob_rest_offsets(IntPtr h, uint frame,
            [Out] float[] offsets, UIntPtr cap);
        [DllImport(Library)]
        public static extern UIntPtr mograph_rotation_restore_arena_bytes(IntPtr h, ref MotionPath p,
            uint frames);
        [DllImport(Library)]
        public static extern Status mograph_restore_rotations(IntPtr h, ref MotionPath p, float[] start,
            float[] end, UIntPtr poseLen, float[] startRotations, float[] endRotations,
            UIntPtr rotationsLen, ref RestoreOptions o, [Out] byte[] arena, UIntPtr arenaLen,
            [Out] float[] rotations, UIntPtr rotationsOutLen, [Out] float[] translations,
            UIntPtr translationsLen);

        [DllImport(Library)]
        public static extern Status mograph_blob_frame_rotations(IntPtr h, uint frame, [Out] float[] rotations,
            UIntPtr rotationsCap, [Out] float[] translations, UIntPtr translationsCap);
        [DllImport(Library)]
        public static extern Status mograph_source_pose(IntPtr h, float[] rotations, UIntPtr rotationsLen,
            float[] translations, UIntPtr translationsLen, uint frame, [Out] float[] pose, UIntPtr poseLen);

        /// <summary>The runtime's message for a status (any value).</summary>
        public static string Message(Status s)
        {
            return Marshal.PtrToStringAnsi(mograph_error_message((int)s));
        }

        public static void Check(Status s, string what)
        {
            if (s != Status.Ok) throw new MographException(s, what);
        }

        internal static UIntPtr Len(int n) { return (UIntPtr)(uint)n; }
        internal static UIntPtr Len(float[] a) { return a == null ? UIntPtr.Zero : Len(a.Length); }
    }

    /// <summary>
    /// An opened blob (a `.mgb` file's bytes) and the queries on it. Not thread-safe: use one
    /// Graph per thread (each opens the same bytes without copying them).
    /// </summary>
    public sealed class Graph : IDisposable
    {
        private GCHandle pinned;
        private IntPtr bytes;
        private IntPtr handleMemory;
        private IntPtr handle;
        private byte[] arena = new byte[0];
        private readonly int bytesLength;

        /// <summary>Validates the blob (checksums, every section) and opens it.</summary>
        public static Graph Open(byte[] blob)
        {
            if (blob == null) throw new ArgumentNullException("blob");
            return new Graph(blob);
        }

        private Graph(byte[] blob)
        {
            if (Native.mograph_abi_version() != Native.AbiVersion)
                throw new InvalidOperationException("the native mograph library has ABI version "
                    + Native.mograph_abi_version() + ", this binding was written for "
                    + Native.AbiVersion + ": use the library and binding of one release");
            bytesLength = blob.Length;
            pinned = GCHandle.Alloc(blob, GCHandleType.Pinned);
            bytes = pinned.AddrOfPinnedObject();
            // AllocHGlobal is aligned for any primitive type, which covers mograph_blob_align.
            int size = (int)(uint)Native.mograph_blob_size();
            handleMemory = Marshal.AllocHGlobal(size);
            Status s = Native.mograph_blob_open(bytes, Native.Len(blob.Length), handleMemory,
                Native.Len(size), out handle);
            if (s != Status.Ok)
            {
                Dispose();
                throw new MographException(s, "mograph_blob_open");
            }
        }

        private IntPtr H
        {
            get
            {
                if (handle == IntPtr.Zero) throw new ObjectDisposedException("Graph");
                return handle;
            }
        }

        public int Joints { get { return (int)Native.mograph_blob_joints(H); } }
        public int Frames { get { return (int)Native.mograph_blob_frames(H); } }
        public int Nodes { get { return (int)Native.mograph_blob_nodes(H); } }
        public int Takes { get { return (int)Native.mograph_blob_sequences(H); } }
        public float Fps { get { return Native.mograph_blob_fps(H); } }
        /// <summary>The shared floor's height; NaN for a blob built with --keep-heights.</summary>
        public float FloorHeight { get { return Native.mograph_blob_floor_height(H); } }
        public int BlobBytes { get { return bytesLength; } }
        /// <summary>Joints of the source skeleton's rotations (0 without rotations).</summary>
        public int SourceJoints { get { return (int)Native.mograph_blob_source_joints(H); } }
        public int TranslationSlots { get { return (int)Native.mograph_blob_translation_slots(H); } }

        /// <summary>The source skeleton's parents (-1 for the root), for RestoreRotations.</summary>
        public int[] SourceParents()
        {
            int[] p = new int[SourceJoints];
            Native.Check(Native.mograph_blob_source_skeleton(H, p, Native.Len(p.Length), null,
                UIntPtr.Zero), "mograph_blob_source_skeleton");
            return p;
        }

        /// <summary>
        /// The source skeleton's rest offsets (x, y, z from the parent, metres) of the take
        /// holding database frame `frame`; draw a result on its first segment's
        /// (`path.GetSegment(0).First`).
        /// </summary>
        public float[] RestOffsets(uint frame)
        {
            float[] o = new float[3 * SourceJoints];
            Native.Check(Native.mograph_blob_rest_offsets(H, frame, o, Native.Len(o)),
                "mograph_blob_rest_offsets");
            return o;
        }

        public Take GetTake(int index)
        {
            Take seq;
            Native.Check(Native.mograph_blob_sequence(H, (uint)index, out seq), "mograph_blob_sequence");
            return seq;
        }

        /// <summary>Each canonical joint's parent (-1 for the root).</summary>
        public int[] Parents()
        {
            int[] p = new int[Joints];
            Native.Check(Native.mograph_blob_parents(H, p, Native.Len(p.Length)), "mograph_blob_parents");
            return p;
        }

        /// <summary>Database frame `frame` as a pose.</summary>
        public float[] Pose(int frame)
        {
            float[] pose = new float[3 * Joints];
            Native.Check(Native.mograph_blob_pose(H, (uint)frame, pose, Native.Len(pose)),
                "mograph_blob_pose");
            return pose;
        }

        // The one arena, grown to the largest query so far. A size of 0 (options the
        // runtime refuses) is passed on as it is: the call then says what is wrong.
        private byte[] Arena(UIntPtr need)
        {
            ulong n = need.ToUInt64();
            if ((ulong)arena.Length < n) arena = new byte[n];
            return arena;
        }

        /// <summary>The `k` database frames most like `pose`, best first.</summary>
        public PoseMatch[] SearchPoses(float[] pose, int k, SearchMode search)
        {
            var found = new PoseMatch[Math.Max(k, 0)];
            int n = SearchPoses(pose, search, found);
            Array.Resize(ref found, n);
            return found;
        }

        /// <summary>SearchPoses into `matches` (reused from call to call); returns how many.</summary>
        public int SearchPoses(float[] pose, SearchMode search, PoseMatch[] matches)
        {
            if (matches == null) throw new ArgumentNullException("matches");
            UIntPtr need = Native.mograph_pose_search_arena_bytes(ref search);
            byte[] a = Arena(need);
            UIntPtr n;
            Native.Check(Native.mograph_pose_search(H, pose, Native.Len(pose), ref search, a,
                need, matches, Native.Len(matches.Length), out n), "mograph_pose_search");
            return (int)n.ToUInt32();
        }

        /// <summary>
        /// Up to `k` different paths from `start` to `end` lasting `frames` frames (both
        /// included), best first; empty when no path connects the poses.
        /// </summary>
        public MotionPath[] Complete(float[] start, float[] end, int frames, int k, CompletionOptions options)
        {
            MotionPath[] paths = MotionPath.NewArray(k);
            int found = Complete(start, end, frames, options, paths);
            Array.Resize(ref paths, found);
            return paths;
        }

        /// <summary>
        /// Complete into `paths` (from MotionPath.NewArray, reused from call to call): as
        /// many results as it holds at most; returns how many were found.
        /// </summary>
        public int Complete(float[] start, float[] end, int frames, CompletionOptions options,
            MotionPath[] paths)
        {
            if (paths == null) throw new ArgumentNullException("paths");
            UIntPtr need = Native.mograph_completion_arena_bytes(H, ref options);
            byte[] a = Arena(need);
            UIntPtr found;
            SameLength(start, end, Status.BadPose, "Complete: poses");
            Native.Check(Native.mograph_complete(H, start, end, Native.Len(start), (uint)frames,
                ref options, a, need, paths, Native.Len(paths.Length), out found), "mograph_complete");
            return (int)found.ToUInt32();
        }

        /// <summary>
        /// Up to `k` different futures of `horizon` frames after the observed poses
        /// `history` (whole poses, oldest first), best first.
        /// </summary>
        public MotionPath[] Predict(float[] history, int horizon, int k, PredictionOptions options)
        {
            MotionPath[] paths = MotionPath.NewArray(k);
            int found = Predict(history, horizon, options, paths);
            Array.Resize(ref paths, found);
            return paths;
        }

        /// <summary>Predict into `paths` (reused from call to call); returns how many.</summary>
        public int Predict(float[] history, int horizon, PredictionOptions options, MotionPath[] paths)
        {
            if (paths == null) throw new ArgumentNullException("paths");
            UIntPtr need = Native.mograph_prediction_arena_bytes(ref options);
            // The optional cache of sampled poses: the same answers, several times faster.
            ulong total = need.ToUInt64()
                + Native.mograph_prediction_cache_bytes(H, ref options, Native.Len(paths.Length)).ToUInt64();
            byte[] a = Arena((UIntPtr)total);
            UIntPtr found;
            Native.Check(Native.mograph_predict(H, history, Native.Len(history), (uint)horizon,
                ref options, a, (UIntPtr)total, paths, Native.Len(paths.Length), out found),
                "mograph_predict");
            return (int)found.ToUInt32();
        }

        /// <summary>
        /// The path as `frames` frames of joint positions (frame-major, x, y, z per joint),
        /// starting on `start` and, for a completion, ending on `end` (null for a
        /// prediction: then `start` is the last observed pose and frames = horizon + 1).
        /// </summary>
        public float[] Restore(MotionPath path, float[] start, float[] end, int frames, RestoreOptions options)
        {
            float[] outFrames = new float[FloatsFor(frames, 3 * Joints, "Restore")];
            Restore(path, start, end, options, outFrames);
            return outFrames;
        }

        /// <summary>
        /// Restore into `frames` (reused from call to call): as many frames as it holds
        /// whole poses, at least 2.
        /// </summary>
        public void Restore(MotionPath path, float[] start, float[] end, RestoreOptions options,
            float[] frames)
        {
            CheckPath(path);
            if (frames == null) throw new ArgumentNullException("frames");
            int n = frames.Length / Math.Max(3 * Joints, 1);
            UIntPtr need = Native.mograph_restore_arena_bytes(H, ref path, (uint)n);
            byte[] a = Arena(need);
            SameLength(start, end, Status.BadPose, "Restore: poses");
            Native.Check(Native.mograph_restore(H, ref path, start, end, Native.Len(start),
                ref options, a, need, frames, Native.Len(frames)), "mograph_restore");
        }

        /// <summary>
        /// The path on the source skeleton (graphs built with rotations): local rotations and
        /// translations per frame. `startRotations` / `endRotations` (4 floats a source
        /// joint, or null) are met when given.
        /// </summary>
        public Rotations RestoreRotations(MotionPath path, float[] start, float[] end, int frames,
            float[] startRotations, float[] endRotations, RestoreOptions options)
        {
            Rotations r = NewRotations(frames);
            RestoreRotations(path, start, end, startRotations, endRotations, options, r);
            return r;
        }

        /// <summary>Room for `frames` frames of RestoreRotations' output, to reuse.</summary>
        public Rotations NewRotations(int frames)
        {
            int joints = SourceJoints, slots = TranslationSlots;
            if (joints == 0)
                throw new InvalidOperationException("the graph has no rotations: build it with --rotations");
            return new Rotations
            {
                Quaternions = new float[FloatsFor(frames, 4 * joints, "NewRotations")],
                Translations = new float[FloatsFor(frames, 3 * slots, "NewRotations")],
                Frames = frames,
            };
        }

        // The runtime reads as many floats at `end` as `start` has: a shorter `end` would
        // be read past its end.
        private static void SameLength(float[] start, float[] end, Status status, string what)
        {
            if (start != null && end != null && start.Length != end.Length)
                throw new MographException(status,
                    what + ": start has " + start.Length + " floats, end " + end.Length);
        }

        // The floats of `frames` frames of `perFrame` each, as a status (not an
        // OverflowException from a negative or wrapped array size): a restore needs at least
        // 2 frames, and one .NET array holds at most int.MaxValue floats.
        private static int FloatsFor(int frames, int perFrame, string what)
        {
            if (frames < 2)
                throw new MographException(Status.OutputTooSmall,
                    what + ": frames = " + frames + ", a restore needs at least 2");
            long n = (long)frames * perFrame;
            if (n > int.MaxValue)
                throw new MographException(Status.BadOption,
                    what + ": " + frames + " frames do not fit one array");
            return (int)n;
        }

        /// <summary>RestoreRotations into `into` (from NewRotations, reused), its Frames frames.</summary>
        public void RestoreRotations(MotionPath path, float[] start, float[] end,
            float[] startRotations, float[] endRotations, RestoreOptions options, Rotations into)
        {
            CheckPath(path);
            if (into == null) throw new ArgumentNullException("into");
            UIntPtr need = Native.mograph_rotation_restore_arena_bytes(H, ref path, (uint)into.Frames);
            byte[] a = Arena(need);
            int rotationsLen = startRotations != null ? startRotations.Length
                : endRotations != null ? endRotations.Length : 0;
            SameLength(start, end, Status.BadPose, "RestoreRotations: poses");
            SameLength(startRotations, endRotations, Status.BadLength, "RestoreRotations: rotations");
            Native.Check(Native.mograph_restore_rotations(H, ref path, start, end, Native.Len(start),
                startRotations, endRotations, Native.Len(rotationsLen), ref options, a, need,
                into.Quaternions, Native.Len(into.Quaternions), into.Translations,
                Native.Len(into.Translations)), "mograph_restore_rotations");
        }

        /// <summary>
        /// A character's pose as the query pose the searches take (3 floats a joint, Joints
        /// of them): forward kinematics of `rotations` (4 floats w, x, y, z a source joint,
        /// local, the root's in the world) and `translations` (3 floats a slot: the root's,
        /// then each animated joint's local one; metres, Y up) on the bone lengths of the
        /// take holding database frame `frame`. Pass the same rotations to RestoreRotations
        /// as `startRotations`. Converted from Unity's left-handed frame first if need be.
        /// </summary>
        public float[] SourcePose(float[] rotations, float[] translations, uint frame = 0)
        {
            float[] pose = new float[3 * Joints];
            SourcePose(rotations, translations, frame, pose);
            return pose;
        }

        /// <summary>
        /// Database frame `frame` as the source skeleton plays it, into `rotations` (4 *
        /// SourceJoints floats) and `translations` (3 * TranslationSlots): what SourcePose takes.
        /// </summary>
        public void FrameRotations(uint frame, float[] rotations, float[] translations)
        {
            Native.Check(Native.mograph_blob_frame_rotations(H, frame, rotations, Native.Len(rotations),
                translations, Native.Len(translations)), "mograph_blob_frame_rotations");
        }

        /// <summary>SourcePose into `into` (3 * Joints floats, reused: no garbage per frame).</summary>
        public void SourcePose(float[] rotations, float[] translations, uint frame, float[] into)
        {
            Native.Check(Native.mograph_source_pose(H, rotations, Native.Len(rotations), translations,
                Native.Len(translations), frame, into, Native.Len(into)), "mograph_source_pose");
        }

        private static void CheckPath(MotionPath path)
        {
            if (path.Count == 0) throw new ArgumentException("an empty path (not one a search returned)");
        }

        public void Dispose()
        {
            handle = IntPtr.Zero;
            if (handleMemory != IntPtr.Zero)
            {
                Marshal.FreeHGlobal(handleMemory);
                handleMemory = IntPtr.Zero;
            }
            if (pinned.IsAllocated) pinned.Free();
            bytes = IntPtr.Zero;
            GC.SuppressFinalize(this);
        }

        ~Graph()
        {
            // Without Dispose the handle memory and the pin are released here.
            if (handleMemory != IntPtr.Zero) Marshal.FreeHGlobal(handleMemory);
            if (pinned.IsAllocated) pinned.Free();
        }
    }
}
