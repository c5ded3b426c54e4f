// C# test of the binding capi/csharp/Mograph.cs, the twin of tests/c/test.c: loads the
// golden blob, runs the golden queries through Mograph.Graph and checks them against the
// golden answers, then the error paths. Run by capi/tests/csharp.rs:
//
//   mono GoldenTest.exe BLOB QUERIES
//
// QUERIES is the golden file flattened to tokens by capi/tests/common/mod.rs. Prints PASS
// and exits 0 when everything agrees.

using System;
using System.Globalization;
using System.IO;
using System.Runtime.InteropServices;
using Mograph;

static class GoldenTest
{
    static int failures;
    static float worstDistance, worstCost, worstPosition, worstRotation;
    static float tolDistance, tolCost, tolPosition, tolRotation;
    static string[] tokens;
    static int at;

    static void Check(bool ok, string what)
    {
        if (!ok)
        {
            Console.Error.WriteLine("FAIL: " + what);
            failures++;
        }
    }

    static string Word() { return tokens[at++]; }

    static void Expect(string w)
    {
        string got = Word();
        if (got != w) throw new Exception("expected '" + w + "' in the query file, got '" + got + "'");
    }

    static uint U() { return uint.Parse(Word(), CultureInfo.InvariantCulture); }

    static float F() { return float.Parse(Word(), NumberStyles.Float, CultureInfo.InvariantCulture); }

    static float[] Floats(int n)
    {
        var v = new float[n];
        for (int i = 0; i < n; i++) v[i] = F();
        return v;
    }

    static SearchMode ReadSearch()
    {
        return new SearchMode { Mode = U(), Probes = U(), Rerank = U() };
    }

    static RestoreOptions ReadRestore()
    {
        Expect("restore");
        RestoreOptions r = RestoreOptions.Default;
        r.Blend = U();
        r.SmoothSigma = F();
        r.SmoothRadius = U();
        r.Transition = U();
        r.FootLock = U();
        r.ContactHeight = F();
        r.ContactSpeed = F();
        r.LockBlend = U();
        r.LockRadius = F();
        r.KneeRate = F();
        r.PlaceEnd = U();
        r.FootLockRotations = U();
        return r;
    }

    static void CheckPaths(string name, Graph g, MotionPath[] paths, float[] start, float[] end,
        RestoreOptions r)
    {
        Expect("paths");
        int want = (int)U();
        Check(paths.Length == want, name + ": " + paths.Length + " paths, expected " + want);
        for (int i = 0; i < want; i++)
        {
            uint count = U();
            float cost = F();
            bool have = i < paths.Length;
            Check(have && paths[i].Count == count, name + ": path " + i + " segment count");
            for (int s = 0; s < count; s++)
            {
                uint first = U(), last = U();
                Check(have && s < paths[i].Count && paths[i].GetSegment(s).First == first
                    && paths[i].GetSegment(s).Last == last,
                    name + ": path " + i + " segment " + s + ": expected [" + first + ", " + last + "]");
            }
            if (have)
            {
                float d = Math.Abs(paths[i].Cost - cost) / Math.Max(1f, Math.Abs(cost));
                worstCost = Math.Max(worstCost, d);
                Check(d <= tolCost, name + ": path " + i + " cost " + paths[i].Cost + ", expected " + cost);
            }
        }
        Expect("restored");
        int frames = (int)U();
        U(); // the restore's arena bytes: Graph sizes its arena itself
        int samples = (int)U();
        if (paths.Length == 0)
        {
            Check(samples == 0, name + ": no path to restore");
            CompareRotations(name, g, paths, start, end, r);
            return;
        }
        float[] restored = g.Restore(paths[0], start, end, frames, r);
        long before = GC.GetAllocatedBytesForCurrentThread();
        g.Restore(paths[0], start, end, r, restored);
        long garbage = GC.GetAllocatedBytesForCurrentThread() - before;
        Check(garbage == 0, name + ": Restore into a reused array allocated " + garbage + " bytes");
        int poseLen = 3 * g.Joints;
        for (int k = 0; k < samples; k++)
        {
            int f = (int)U();
            float[] wantPose = Floats(poseLen);
            for (int c = 0; c < poseLen; c++)
            {
                float d = Math.Abs(restored[f * poseLen + c] - wantPose[c]);
                worstPosition = Math.Max(worstPosition, d);
                Check(d <= tolPosition, name + ": restored frame " + f + " coordinate " + c + " off by " + d);
            }
        }
        CompareRotations(name, g, paths, start, end, r);
    }

    // The best path's rotations against the golden samples: rotations within tolRotation,
    // translations within tolPosition.
    static void CompareRotations(string name, Graph g, MotionPath[] paths, float[] start, float[] end,
        RestoreOptions r)
    {
        Expect("rotated");
        int frames = (int)U();
        U(); // the rotation restore's arena bytes: Graph sizes its arena itself
        int joints = (int)U(), slots = (int)U(), samples = (int)U();
        if (paths.Length == 0)
        {
            Check(samples == 0, name + ": no path to restore");
            return;
        }
        Check(joints == g.SourceJoints && slots == g.TranslationSlots, name + ": rotation shapes");
        Rotations rot = g.RestoreRotations(paths[0], start, end, frames, null, null, r);
        for (int k = 0; k < samples; k++)
        {
            int f = (int)U();
            float[] wantT = Floats(3 * slots), wantQ = Floats(4 * joints);
            for (int c = 0; c < 3 * slots; c++)
            {
                float d = Math.Abs(rot.Translations[f * 3 * slots + c] - wantT[c]);
                worstPosition = Math.Max(worstPosition, d);
                Check(d <= tolPosition, name + ": rotated frame " + f + " translation " + c + " off by " + d);
            }
            for (int c = 0; c < 4 * joints; c++)
            {
                float d = Math.Abs(rot.Quaternions[f * 4 * joints + c] - wantQ[c]);
                worstRotation = Math.Max(worstRotation, d);
                Check(d <= tolRotation, name + ": rotated frame " + f + " rotation " + c + " off by " + d);
            }
        }
    }

    static void RunSearch(Graph g)
    {
        string name = Word();
        SearchMode s = ReadSearch();
        int results = (int)U();
        Expect("pose");
        float[] pose = Floats(3 * g.Joints);
        Expect("arena_bytes");
        uint arenaBytes = U();
        Check(Native.mograph_pose_search_arena_bytes(ref s).ToUInt64() == arenaBytes, name + ": arena bytes");
        PoseMatch[] found = g.SearchPoses(pose, results, s);
        Expect("matches");
        int want = (int)U();
        Check(found.Length == want, name + ": " + found.Length + " matches, expected " + want);
        for (int i = 0; i < want; i++)
        {
            uint frame = U();
            float dist = F();
            if (i >= found.Length) continue;
            Check(found[i].Frame == frame, name + ": match " + i + " frame " + found[i].Frame + ", expected " + frame);
            float d = Math.Abs(found[i].Distance - dist);
            worstDistance = Math.Max(worstDistance, d);
            Check(d <= tolDistance, name + ": match " + i + " distance off by " + d);
        }
        Console.WriteLine(name + ": " + found.Length + " matches, best frame " + (found.Length > 0 ? found[0].Frame : 0));
    }

    static void RunCompletion(Graph g)
    {
        string name = Word();
        int frames = (int)U();
        int k = (int)U();
        Expect("options");
        CompletionOptions o = CompletionOptions.Default;
        o.MaxJumps = U();
        o.Beam = U();
        o.StartCandidates = U();
        o.EndCandidates = U();
        o.CandidatePool = U();
        o.Search = ReadSearch();
        o.SpeedTolerance = F();
        o.MinSegment = U();
        o.MaxOverlap = F();
        o.DurationWeight = F();
        o.Finished = U();
        o.SlideWeight = F();
        o.PlacementWeight = F();
        RestoreOptions r = ReadRestore();
        Expect("start");
        float[] start = Floats(3 * g.Joints);
        Expect("end");
        float[] end = Floats(3 * g.Joints);
        Expect("arena_bytes");
        uint arenaBytes = U();
        IntPtr none = IntPtr.Zero;
        Check(Native.mograph_completion_arena_bytes(none, ref o).ToUInt64() == 0, name + ": arena bytes for no blob");

        // Error paths: each a MographException with the runtime's status, never a crash.
        CompletionOptions bad = o;
        bad.MaxJumps = 99;
        Check(Throws(() => g.Complete(start, end, frames, k, bad)) == Status.BadOption, name + ": 99 jumps");
        float[] shortPose = new float[start.Length - 3];
        Check(Throws(() => g.Complete(shortPose, end, frames, k, o)) == Status.BadPose, name + ": short pose");
        Check(Throws(() => g.Complete(start, shortPose, frames, k, o)) == Status.BadPose, name + ": short end pose");
        Check(Throws(() => g.Complete(null, end, frames, k, o)) == Status.NullPointer, name + ": no start pose");
        float[] nan = (float[])start.Clone();
        nan[4] = float.NaN;
        Check(Throws(() => g.Complete(nan, end, frames, k, o)) == Status.BadPose, name + ": NaN pose");

        MotionPath[] paths = g.Complete(start, end, frames, k, o);
        // Into a caller's array, twice (what a game loop does): the same results each time.
        MotionPath[] reused = MotionPath.NewArray(k);
        for (int round = 0; round < 2; round++)
        {
            long before = GC.GetAllocatedBytesForCurrentThread();
            int n = g.Complete(start, end, frames, o, reused);
            long garbage = GC.GetAllocatedBytesForCurrentThread() - before;
            // Once the arena has grown (round 0), a query makes no garbage: MotionPath is
            // blittable, so the array goes to the library pinned, not marshalled.
            if (round == 1) Check(garbage == 0, name + ": Complete into a reused array allocated " + garbage + " bytes");
            Check(n == paths.Length, name + ": " + n + " results into a reused array");
            for (int i = 0; i < n && i < paths.Length; i++)
                Check(reused[i].Cost == paths[i].Cost && reused[i].Count == paths[i].Count,
                    name + ": reused result " + i);
        }
        Console.WriteLine(name + ": " + paths.Length + " paths, best cost "
            + (paths.Length > 0 ? paths[0].Cost.ToString("F6", CultureInfo.InvariantCulture) : "-")
            + ", " + (paths.Length > 0 ? paths[0].Jumps : 0) + " jumps, arena " + arenaBytes);
        CheckPaths(name, g, paths, start, end, r);
        if (paths.Length > 0 && g.SourceJoints > 0) CheckRotations(name, g, paths[0], start, end, frames, r);
    }

    // Beyond the golden values (CompareRotations): the call's shapes, that a reused output
    // allocates nothing and that what comes back is a playable animation.
    static void CheckRotations(string name, Graph g, MotionPath path, float[] start, float[] end,
        int frames, RestoreOptions r)
    {
        Rotations rot = g.RestoreRotations(path, start, end, frames, null, null, r);
        long before = GC.GetAllocatedBytesForCurrentThread();
        g.RestoreRotations(path, start, end, null, null, r, rot);
        long garbage = GC.GetAllocatedBytesForCurrentThread() - before;
        Check(garbage == 0, name + ": RestoreRotations into a reused one allocated " + garbage + " bytes");
        int joints = g.SourceJoints, slots = g.TranslationSlots;
        Check(rot.Quaternions.Length == frames * 4 * joints && rot.Translations.Length == frames * 3 * slots,
            name + ": rotation restore sizes");
        float worst = 0;
        for (int q = 0; q < frames * joints; q++)
        {
            float n = 0;
            for (int c = 0; c < 4; c++) n += rot.Quaternions[4 * q + c] * rot.Quaternions[4 * q + c];
            worst = Math.Max(worst, Math.Abs((float)Math.Sqrt(n) - 1));
        }
        Check(worst < 1e-3f, name + ": a rotation is not a unit quaternion (off by " + worst + ")");
        foreach (float t in rot.Translations) Check(!float.IsNaN(t) && !float.IsInfinity(t), name + ": translation");
        Check(Throws(() => g.RestoreRotations(path, start, end, frames, new float[5], null, r)) != Status.Ok,
            name + ": start rotations of the wrong length");
        // Frame counts that would make a negative or wrapped array size are statuses, not
        // an OverflowException.
        Check(Throws(() => g.Restore(path, start, end, -1, r)) == Status.OutputTooSmall, name + ": -1 frames");
        Check(Throws(() => g.Restore(path, start, end, 1, r)) == Status.OutputTooSmall, name + ": 1 frame");
        Check(Throws(() => g.Restore(path, start, end, int.MaxValue, r)) == Status.BadOption,
            name + ": int.MaxValue frames");
        Check(Throws(() => g.NewRotations(-5)) == Status.OutputTooSmall, name + ": -5 rotation frames");
        // An end pose (or end rotations) shorter than the start's would be read past its end.
        if (end != null)
        {
            float[] shortEnd = new float[end.Length - 3];
            Check(Throws(() => g.Restore(path, start, shortEnd, frames, r)) == Status.BadPose, name + ": short end pose");
            Check(Throws(() => g.RestoreRotations(path, start, shortEnd, frames, null, null, r)) == Status.BadPose,
                name + ": short end pose for the rotations");
        }
        Check(Throws(() => g.RestoreRotations(path, start, end, frames, new float[4 * g.SourceJoints],
            new float[4], r)) == Status.BadLength, name + ": end rotations shorter than the start's");
        // Unity's left-handed frame: forward kinematics of the converted rotations and
        // offsets must land every joint where the mirrored original lands.
        int[] parents = g.SourceParents();
        float[] offsets = g.RestOffsets(path.GetSegment(0).First);
        float[] rh = Fk(parents, offsets, rot, slots, frames / 2);
        LeftHanded.Points(rh);
        float[] lhOffsets = (float[])offsets.Clone();
        LeftHanded.Points(lhOffsets);
        var lh = new Rotations
        {
            Quaternions = (float[])rot.Quaternions.Clone(),
            Translations = (float[])rot.Translations.Clone(),
            Frames = rot.Frames,
        };
        LeftHanded.Rotations(lh.Quaternions);
        LeftHanded.Points(lh.Translations);
        float[] mirrored = Fk(parents, lhOffsets, lh, slots, frames / 2);
        float off = 0;
        for (int i = 0; i < rh.Length; i++) off = Math.Max(off, Math.Abs(rh[i] - mirrored[i]));
        Check(off < 1e-4f, name + ": the left-handed conversion moves a joint by " + off + " m");
        // Mirroring the points but not the rotations does not pass: the test can fail.
        lh.Quaternions = rot.Quaternions;
        float[] unrotated = Fk(parents, lhOffsets, lh, slots, frames / 2);
        float moved = 0;
        for (int i = 0; i < rh.Length; i++) moved = Math.Max(moved, Math.Abs(rh[i] - unrotated[i]));
        Check(moved > 0.01f, name + ": unconverted rotations land within " + moved + " m too");
        Console.WriteLine(name + ": rotations of " + joints + " source joints over " + frames
            + " frames, unit within " + worst + ", left-handed FK within " + off
            + " m (unconverted rotations: " + moved + " m)");
        // The runtime's FK of a frame's rotations (a character's pose as a query): every
        // canonical joint lies on a source joint of the managed FK, or midway between two.
        uint first = path.GetSegment(0).First;
        int k = frames / 2;
        float[] fq = new float[4 * joints], ft = new float[3 * slots];
        Array.Copy(rot.Quaternions, 4 * joints * k, fq, 0, fq.Length);
        Array.Copy(rot.Translations, 3 * slots * k, ft, 0, ft.Length);
        float[] pose = g.SourcePose(fq, ft, first);
        float[] fk = Fk(parents, offsets, rot, slots, k);
        float farthest = 0;
        for (int c = 0; c < g.Joints; c++)
        {
            float best = float.MaxValue;
            for (int a = 0; a < joints; a++)
                for (int b = a; b < joints; b++)
                {
                    float d = 0;
                    for (int x = 0; x < 3; x++)
                    {
                        float m = (fk[3 * a + x] + fk[3 * b + x]) / 2 - pose[3 * c + x];
                        d += m * m;
                    }
                    best = Math.Min(best, (float)Math.Sqrt(d));
                }
            farthest = Math.Max(farthest, best);
        }
        Check(farthest < 1e-4f,
            name + ": SourcePose lands " + farthest + " m from the managed FK");
        before = GC.GetAllocatedBytesForCurrentThread();
        g.SourcePose(fq, ft, first, pose);
        garbage = GC.GetAllocatedBytesForCurrentThread() - before;
        Check(garbage == 0, name + ": SourcePose into a reused array allocated " + garbage + " bytes");
        Check(Throws(() => g.SourcePose(new float[8], ft, first)) == Status.BadPose,
            name + ": SourcePose of too few rotations");
        Check(Throws(() => g.SourcePose(fq, ft, (uint)g.Frames + 5)) == Status.OutOfRange,
            name + ": SourcePose on a frame past the blob");
        // A stored frame as the source skeleton plays it comes back as its database pose.
        g.FrameRotations(first, fq, ft);
        float[] stored = g.SourcePose(fq, ft, first), db = g.Pose((int)first);
        float storedOff = 0;
        for (int i = 0; i < stored.Length; i++) storedOff = Math.Max(storedOff, Math.Abs(stored[i] - db[i]));
        Check(storedOff < 2e-3f, name + ": SourcePose of stored frame " + first + " lands " + storedOff + " m off");
        Check(Throws(() => g.FrameRotations((uint)g.Frames, fq, ft)) == Status.OutOfRange,
            name + ": FrameRotations past the last frame");
        Console.WriteLine(name + ": SourcePose within " + farthest + " m of the managed FK, "
            + storedOff + " m of a stored frame's pose");
    }

    // Global joint positions of one frame: parents before children, the root at its
    // translation (slot 0), each child at its parent plus the parent's rotation of its offset.
    static float[] Fk(int[] parents, float[] offsets, Rotations r, int slots, int frame)
    {
        int n = parents.Length;
        var pos = new float[3 * n];
        var rot = new float[4 * n];
        for (int j = 0; j < n; j++)
        {
            int q = 4 * (frame * n + j);
            float[] local = { r.Quaternions[q], r.Quaternions[q + 1], r.Quaternions[q + 2], r.Quaternions[q + 3] };
            int p = parents[j];
            if (p < 0)
            {
                Array.Copy(local, 0, rot, 4 * j, 4);
                Array.Copy(r.Translations, 3 * frame * slots, pos, 3 * j, 3);
                continue;
            }
            Check(p < j, "parent " + p + " after joint " + j);
            float[] pr = { rot[4 * p], rot[4 * p + 1], rot[4 * p + 2], rot[4 * p + 3] };
            float[] m = Mul(pr, local);
            Array.Copy(m, 0, rot, 4 * j, 4);
            float[] v = { 0, offsets[3 * j], offsets[3 * j + 1], offsets[3 * j + 2] };
            float[] w = Mul(Mul(pr, v), new[] { pr[0], -pr[1], -pr[2], -pr[3] });
            for (int c = 0; c < 3; c++) pos[3 * j + c] = pos[3 * p + c] + w[c + 1];
        }
        return pos;
    }

    // Hamilton product of w, x, y, z quaternions.
    static float[] Mul(float[] a, float[] b)
    {
        return new[]
        {
            a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
            a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
            a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
            a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
        };
    }

    static void RunPrediction(Graph g)
    {
        string name = Word();
        int observed = (int)U();
        int horizon = (int)U();
        int k = (int)U();
        Expect("options");
        PredictionOptions o = PredictionOptions.Default;
        o.MaxJumps = U();
        o.Beam = U();
        o.StartCandidates = U();
        o.StartPool = U();
        o.Search = ReadSearch();
        o.Alpha = F();
        o.MinSegment = U();
        o.MaxOverlap = F();
        o.Finished = U();
        o.SpreadPool = U();
        RestoreOptions r = ReadRestore();
        Expect("history");
        int poseLen = 3 * g.Joints;
        float[] history = Floats(observed * poseLen);
        Expect("arena_bytes");
        uint arenaBytes = U();
        Check(Native.mograph_prediction_arena_bytes(ref o).ToUInt64() == arenaBytes, name + ": arena bytes");
        MotionPath[] paths = g.Predict(history, horizon, k, o);
        MotionPath[] reused = MotionPath.NewArray(k);
        g.Predict(history, horizon, o, reused);
        long before = GC.GetAllocatedBytesForCurrentThread();
        int again = g.Predict(history, horizon, o, reused);
        long garbage = GC.GetAllocatedBytesForCurrentThread() - before;
        Check(again == paths.Length && garbage == 0,
            name + ": Predict into a reused array: " + again + " futures, " + garbage + " bytes allocated");
        Console.WriteLine(name + ": " + paths.Length + " futures, best cost "
            + (paths.Length > 0 ? paths[0].Cost.ToString("F6", CultureInfo.InvariantCulture) : "-"));
        float[] last = new float[poseLen];
        Array.Copy(history, (observed - 1) * poseLen, last, 0, poseLen);
        CheckPaths(name, g, paths, last, null, r);
    }

    static Status Throws(Action a)
    {
        try
        {
            a();
        }
        catch (MographException e)
        {
            return e.Status;
        }
        return Status.Ok;
    }

    static int Main(string[] args)
    {
        if (args.Length != 2)
        {
            Console.Error.WriteLine("usage: GoldenTest BLOB QUERIES");
            return 2;
        }
        byte[] bytes = File.ReadAllBytes(args[0]);
        tokens = File.ReadAllText(args[1]).Split(new[] { ' ', '\n', '\r', '\t' },
            StringSplitOptions.RemoveEmptyEntries);
        Console.WriteLine("mograph " + Marshal.PtrToStringAnsi(Native.mograph_version())
            + ", ABI " + Native.mograph_abi_version() + ", handle " + Native.mograph_blob_size() + " bytes");
        Check(Native.mograph_abi_version() == Native.AbiVersion, "ABI version");

        // The structs as the header lays them out (sizes in the header's comments and
        // capi/src/; the C test uses sizeof on the header itself).
        Check(Marshal.SizeOf(typeof(Take)) == 16, "Take size");
        Check(Marshal.SizeOf(typeof(SearchMode)) == 12, "SearchMode size");
        Check(Marshal.SizeOf(typeof(PoseMatch)) == 8, "PoseMatch size");
        Check(Marshal.SizeOf(typeof(MotionPath)) == 136, "MotionPath size " + Marshal.SizeOf(typeof(MotionPath)));
        Check(Marshal.SizeOf(typeof(CompletionOptions)) == 60, "CompletionOptions size");
        Check(Marshal.SizeOf(typeof(PredictionOptions)) == 48, "PredictionOptions size");
        Check(Marshal.SizeOf(typeof(RestoreOptions)) == 48, "RestoreOptions size");

        // A corrupted copy is refused with a blob status, never a crash.
        int[] offsets = { 0, 9, 14, 18, 25, 100, bytes.Length / 2, bytes.Length - 1 };
        foreach (int off in offsets)
        {
            var bad = (byte[])bytes.Clone();
            bad[off] ^= 0x5a;
            Status s = Throws(() => Graph.Open(bad).Dispose());
            Check(s >= Status.BlobTooShort && s <= Status.BlobInvalid, "corrupted byte " + off + " gave " + s);
            if (off == 0)
            {
                try { Graph.Open(bad); }
                catch (MographException e) { Console.WriteLine("corrupted blob: " + e.Message); }
            }
        }
        var truncated = new byte[10];
        Array.Copy(bytes, truncated, 10);
        Check(Throws(() => Graph.Open(truncated)) == Status.BlobTooShort, "truncated blob");

        using (Graph g = Graph.Open(bytes))
        {
            Expect("joints");
            Check(g.Joints == (int)U(), "joints");
            Expect("floor");
            float floor = F();
            if (floor < 0) Check(float.IsNaN(g.FloorHeight), "floor height, expected NaN");
            else Check(g.FloorHeight == floor, "floor height " + g.FloorHeight + ", expected " + floor);
            Console.WriteLine("blob: " + g.BlobBytes + " bytes, " + g.Frames + " frames, " + g.Joints
                + " joints, " + g.Nodes + " nodes, " + g.Takes + " takes, " + g.Fps + " fps");
            // The database's own frames read back, and a search for one finds it.
            Take seq = g.GetTake(0);
            float[] pose = g.Pose((int)seq.FirstFrame + 5);
            PoseMatch[] self = g.SearchPoses(pose, 1, SearchMode.Exact);
            Check(self.Length == 1 && self[0].Frame == seq.FirstFrame + 5 && self[0].Distance < 1e-3f,
                "an exact search for a database frame finds it");
            Check(g.Parents()[0] == -1, "the root has no parent");
            Check(Throws(() => g.Pose(g.Frames)) == Status.OutOfRange, "a frame past the end");
            Expect("tolerance");
            tolDistance = F();
            tolCost = F();
            tolPosition = F();
            tolRotation = F();
            while (true)
            {
                string w = Word();
                if (w == "search") RunSearch(g);
                else if (w == "completion") RunCompletion(g);
                else if (w == "prediction") RunPrediction(g);
                else if (w == "end") break;
                else throw new Exception("unknown query '" + w + "'");
            }
        }
        Console.WriteLine("worst differences: distance " + worstDistance + ", cost " + worstCost
            + " (relative), position " + worstPosition + " m, rotation " + worstRotation);
        if (failures > 0)
        {
            Console.WriteLine("FAILED (" + failures + " checks)");
            return 1;
        }
        Console.WriteLine("PASS");
        return 0;
    }
}
