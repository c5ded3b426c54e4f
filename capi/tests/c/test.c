/* C test of the mograph C ABI: loads the golden blob, runs the golden queries (pose
 * search, completion + restore, prediction + restore) and checks them against the golden
 * answers, then checks the error paths (corrupted blob, small arena, NULL pointers).
 *
 *   test BLOB QUERIES
 *
 * QUERIES is the golden file flattened to whitespace-separated tokens by
 * capi/tests/c_abi.rs (floats in shortest round-trip form, so strtof reads them back bit
 * for bit). Prints PASS and exits 0 when everything agrees. */
#include "mograph.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int failures = 0;
static float worst_distance = 0, worst_cost = 0, worst_position = 0, worst_rotation = 0;
static float tol_distance, tol_cost, tol_position, tol_rotation;
static FILE *in;

#define CHECK(cond, ...)                                                            \
  do {                                                                              \
    if (!(cond)) {                                                                  \
      fprintf(stderr, "FAIL %s:%d: ", __FILE__, __LINE__);                          \
      fprintf(stderr, __VA_ARGS__);                                                 \
      fputc('\n', stderr);                                                          \
      failures++;                                                                   \
    }                                                                               \
  } while (0)

#define OK(call)                                                                    \
  do {                                                                              \
    MographStatus st_ = (call);                                                     \
    if (st_ != MOGRAPH_STATUS_OK) {                                                 \
      fprintf(stderr, "FAIL %s:%d: %s -> %d (%s)\n", __FILE__, __LINE__, #call,     \
              (int)st_, mograph_error_message((int32_t)st_));                       \
      exit(1);                                                                      \
    }                                                                               \
  } while (0)

static void expect_word(const char *w) {
  char buf[64];
  if (fscanf(in, "%63s", buf) != 1 || strcmp(buf, w) != 0) {
    fprintf(stderr, "FAIL: expected '%s' in the query file, got '%s'\n", w, buf);
    exit(1);
  }
}
static unsigned long read_u(void) {
  unsigned long v;
  if (fscanf(in, "%lu", &v) != 1) { fprintf(stderr, "FAIL: bad integer\n"); exit(1); }
  return v;
}
static float read_f(void) {
  char buf[64];
  if (fscanf(in, "%63s", buf) != 1) { fprintf(stderr, "FAIL: bad float\n"); exit(1); }
  return strtof(buf, NULL);
}
static float *read_floats(size_t n) {
  float *v = malloc(n * sizeof *v);
  for (size_t i = 0; i < n; i++) v[i] = read_f();
  return v;
}
static void *xmalloc(size_t n) {
  void *p = malloc(n ? n : 1);
  if (!p) { fprintf(stderr, "FAIL: out of memory\n"); exit(1); }
  return p;
}
static void note(float *worst, float d) { if (d > *worst) *worst = d; }

static MographSearch read_search(void) {
  MographSearch s;
  s.mode = (uint32_t)read_u();
  s.probes = (uint32_t)read_u();
  s.rerank = (uint32_t)read_u();
  return s;
}

/* A query's restore options, in the order capi/tests/common/mod.rs writes them. */
static MographRestoreOptions read_restore(void) {
  expect_word("restore");
  MographRestoreOptions r;
  r.blend = (uint32_t)read_u();
  r.smooth_sigma = read_f();
  r.smooth_radius = (uint32_t)read_u();
  r.transition = (uint32_t)read_u();
  r.foot_lock = (uint32_t)read_u();
  r.contact_height = read_f();
  r.contact_speed = read_f();
  r.lock_blend = (uint32_t)read_u();
  r.lock_radius = read_f();
  r.knee_rate = read_f();
  r.place_end = (uint32_t)read_u();
  r.foot_lock_rotations = (uint32_t)read_u();
  return r;
}

/* Restores the best path as the source skeleton's rotations and compares the samples
 * with the expected ones: rotations within tol_rotation, translations within
 * tol_position. */
static void check_rotations(const char *name, const MographBlob *blob, const MographPath *path,
                            const float *start, const float *end, size_t pose_len,
                            const MographRestoreOptions *ropt) {
  expect_word("rotated");
  uint32_t frames = (uint32_t)read_u();
  size_t arena_bytes = read_u();
  size_t joints = read_u(), slots = read_u(), samples = read_u();
  if (!path) { CHECK(samples == 0, "%s: no path to restore", name); return; }
  CHECK(joints == mograph_blob_source_joints(blob), "%s: %zu source joints, expected %u", name,
        joints, mograph_blob_source_joints(blob));
  CHECK(slots == mograph_blob_translation_slots(blob), "%s: translation slots", name);
  size_t got_bytes = mograph_rotation_restore_arena_bytes(blob, path, frames);
  CHECK(got_bytes == arena_bytes, "%s: rotation restore arena %zu, expected %zu", name,
        got_bytes, arena_bytes);
  uint8_t *arena = xmalloc(got_bytes);
  size_t nq = (size_t)frames * joints * 4, nt = (size_t)frames * slots * 3;
  float *q = xmalloc(nq * sizeof *q), *t = xmalloc(nt * sizeof *t);
  OK(mograph_restore_rotations(blob, path, start, end, pose_len, NULL, NULL, 0, ropt, arena,
                               got_bytes, q, nq, t, nt));
  for (size_t k = 0; k < samples; k++) {
    uint32_t f = (uint32_t)read_u();
    float *want_t = read_floats(slots * 3), *want_q = read_floats(joints * 4);
    for (size_t c = 0; c < slots * 3; c++) {
      float d = fabsf(t[(size_t)f * slots * 3 + c] - want_t[c]);
      note(&worst_position, d);
      CHECK(d <= tol_position, "%s: rotated frame %u translation %zu off by %g", name, f, c, d);
    }
    for (size_t c = 0; c < joints * 4; c++) {
      float d = fabsf(q[(size_t)f * joints * 4 + c] - want_q[c]);
      note(&worst_rotation, d);
      CHECK(d <= tol_rotation, "%s: rotated frame %u rotation %zu off by %g", name, f, c, d);
    }
    free(want_t);
    free(want_q);
  }
  free(q);
  free(t);
  free(arena);
}

/* Compares paths and the restored best path with the expected ones in the file. */
static void check_paths(const char *name, const MographBlob *blob, const MographPath *paths,
                        size_t found, const float *start, const float *end, size_t pose_len,
                        const MographRestoreOptions *ropt) {
  expect_word("paths");
  size_t want = read_u();
  CHECK(found == want, "%s: %zu paths, expected %zu", name, found, want);
  for (size_t i = 0; i < want; i++) {
    uint32_t count = (uint32_t)read_u();
    float cost = read_f();
    const MographPath *p = i < found ? &paths[i] : NULL;
    CHECK(p && p->count == count, "%s: path %zu: %u segments, expected %u", name, i,
          p ? p->count : 0, count);
    CHECK(p && mograph_path_jumps(p) + 1 == count, "%s: path %zu: jumps", name, i);
    for (uint32_t s = 0; s < count; s++) {
      uint32_t first = (uint32_t)read_u(), last = (uint32_t)read_u();
      CHECK(p && s < MOGRAPH_MAX_SEGMENTS && p->segments[s].first == first &&
                p->segments[s].last == last,
            "%s: path %zu segment %u: expected [%u, %u]", name, i, s, first, last);
    }
    if (p) {
      float d = fabsf(p->cost - cost) / fmaxf(1.0f, fabsf(cost));
      note(&worst_cost, d);
      CHECK(d <= tol_cost, "%s: path %zu cost %.9g, expected %.9g", name, i, p->cost, cost);
    }
  }
  expect_word("restored");
  uint32_t frames = (uint32_t)read_u();
  size_t arena_bytes = read_u();
  size_t samples = read_u();
  if (found == 0) {
    CHECK(samples == 0, "%s: no path to restore", name);
    check_rotations(name, blob, NULL, start, end, pose_len, ropt);
    return;
  }
  size_t got_bytes = mograph_restore_arena_bytes(blob, &paths[0], frames);
  CHECK(got_bytes == arena_bytes, "%s: restore arena %zu, expected %zu", name, got_bytes,
        arena_bytes);
  uint8_t *arena = xmalloc(got_bytes);
  size_t out_len = (size_t)frames * pose_len;
  float *out = xmalloc(out_len * sizeof *out);
  OK(mograph_restore(blob, &paths[0], start, end, pose_len, ropt, arena, got_bytes, out,
                     out_len));
  for (size_t k = 0; k < samples; k++) {
    uint32_t f = (uint32_t)read_u();
    float *want_pose = read_floats(pose_len);
    for (size_t c = 0; c < pose_len; c++) {
      float d = fabsf(out[(size_t)f * pose_len + c] - want_pose[c]);
      note(&worst_position, d);
      CHECK(d <= tol_position, "%s: restored frame %u coordinate %zu off by %g", name, f, c,
            d);
    }
    free(want_pose);
  }
  free(out);
  free(arena);
  check_rotations(name, blob, &paths[0], start, end, pose_len, ropt);
}

static void run_search(const MographBlob *blob, size_t pose_len) {
  char name[64];
  if (fscanf(in, "%63s", name) != 1) exit(1);
  MographSearch s = read_search();
  size_t results = read_u();
  expect_word("pose");
  float *pose = read_floats(pose_len);
  expect_word("arena_bytes");
  size_t arena_bytes = read_u();
  size_t need = mograph_pose_search_arena_bytes(&s);
  CHECK(need == arena_bytes, "%s: arena %zu, expected %zu", name, need, arena_bytes);
  uint8_t *arena = xmalloc(need);
  MographMatch *out = xmalloc(results * sizeof *out);
  size_t n = 0;
  OK(mograph_pose_search(blob, pose, pose_len, &s, arena, need, out, results, &n));
  expect_word("matches");
  size_t want = read_u();
  CHECK(n == want, "%s: %zu matches, expected %zu", name, n, want);
  for (size_t i = 0; i < want; i++) {
    uint32_t frame = (uint32_t)read_u();
    float dist = read_f();
    if (i >= n) continue;
    CHECK(out[i].frame == frame, "%s: match %zu frame %u, expected %u", name, i, out[i].frame,
          frame);
    float d = fabsf(out[i].distance - dist);
    note(&worst_distance, d);
    CHECK(d <= tol_distance, "%s: match %zu distance off by %g", name, i, d);
  }
  printf("%s: %zu matches, best frame %u\n", name, n, n ? out[0].frame : 0);
  free(out);
  free(arena);
  free(pose);
}

static void run_completion(const MographBlob *blob, size_t pose_len) {
  char name[64];
  if (fscanf(in, "%63s", name) != 1) exit(1);
  uint32_t frames = (uint32_t)read_u();
  size_t k = read_u();
  expect_word("options");
  MographCompletionOptions o;
  OK(mograph_completion_options_default(&o));
  o.max_jumps = (uint32_t)read_u();
  o.beam = (uint32_t)read_u();
  o.start_candidates = (uint32_t)read_u();
  o.end_candidates = (uint32_t)read_u();
  o.candidate_pool = (uint32_t)read_u();
  o.search = read_search();
  o.speed_tolerance = read_f();
  o.min_segment = (uint32_t)read_u();
  o.max_overlap = read_f();
  o.duration_weight = read_f();
  o.finished = (uint32_t)read_u();
  o.slide_weight = read_f();
  o.placement_weight = read_f();
  MographRestoreOptions r = read_restore();
  expect_word("start");
  float *start = read_floats(pose_len);
  expect_word("end");
  float *end = read_floats(pose_len);
  expect_word("arena_bytes");
  size_t arena_bytes = read_u();
  size_t need = mograph_completion_arena_bytes(blob, &o);
  CHECK(need == arena_bytes, "%s: arena %zu, expected %zu", name, need, arena_bytes);
  uint8_t *arena = xmalloc(need);
  MographPath *paths = xmalloc(k * sizeof *paths);
  size_t found = 0;

  /* Error paths first: too small an arena, NULL pointers, a bad option. */
  MographStatus st = mograph_complete(blob, start, end, pose_len, frames, &o, arena, need / 2,
                                      paths, k, &found);
  CHECK(st == MOGRAPH_STATUS_ARENA_TOO_SMALL, "%s: half arena gave %d", name, (int)st);
  st = mograph_complete(NULL, start, end, pose_len, frames, &o, arena, need, paths, k, &found);
  CHECK(st == MOGRAPH_STATUS_NULL_POINTER, "%s: NULL blob gave %d", name, (int)st);
  st = mograph_complete(blob, start, end, pose_len - 3, frames, &o, arena, need, paths, k,
                        &found);
  CHECK(st == MOGRAPH_STATUS_BAD_POSE, "%s: short pose gave %d", name, (int)st);
  MographCompletionOptions bad = o;
  bad.max_jumps = 99;
  st = mograph_complete(blob, start, end, pose_len, frames, &bad, arena, need, paths, k,
                        &found);
  CHECK(st == MOGRAPH_STATUS_BAD_OPTION, "%s: 99 jumps gave %d", name, (int)st);

  OK(mograph_complete(blob, start, end, pose_len, frames, &o, arena, need, paths, k, &found));
  printf("%s: %zu paths, best cost %.6f, %u jumps\n", name, found,
         found ? paths[0].cost : 0.0f, found ? mograph_path_jumps(&paths[0]) : 0);
  check_paths(name, blob, paths, found, start, end, pose_len, &r);
  free(paths);
  free(arena);
  free(start);
  free(end);
}

static void run_prediction(const MographBlob *blob, size_t pose_len) {
  char name[64];
  if (fscanf(in, "%63s", name) != 1) exit(1);
  size_t observed = read_u();
  uint32_t horizon = (uint32_t)read_u();
  size_t k = read_u();
  expect_word("options");
  MographPredictionOptions o;
  OK(mograph_prediction_options_default(&o));
  o.max_jumps = (uint32_t)read_u();
  o.beam = (uint32_t)read_u();
  o.start_candidates = (uint32_t)read_u();
  o.start_pool = (uint32_t)read_u();
  o.search = read_search();
  o.alpha = read_f();
  o.min_segment = (uint32_t)read_u();
  o.max_overlap = read_f();
  o.finished = (uint32_t)read_u();
  o.spread_pool = (uint32_t)read_u();
  MographRestoreOptions r = read_restore();
  expect_word("history");
  size_t history_len = observed * pose_len;
  float *history = read_floats(history_len);
  expect_word("arena_bytes");
  size_t arena_bytes = read_u();
  size_t need = mograph_prediction_arena_bytes(&o);
  CHECK(need == arena_bytes, "%s: arena %zu, expected %zu", name, need, arena_bytes);
  uint8_t *arena = xmalloc(need);
  MographPath *paths = xmalloc(k * sizeof *paths);
  size_t found = 0;
  MographStatus st = mograph_predict(blob, history, history_len, horizon, &o, arena, 16,
                                     paths, k, &found);
  CHECK(st == MOGRAPH_STATUS_ARENA_TOO_SMALL, "%s: 16-byte arena gave %d", name, (int)st);
  OK(mograph_predict(blob, history, history_len, horizon, &o, arena, need, paths, k, &found));
  printf("%s: %zu futures, best cost %.6f\n", name, found, found ? paths[0].cost : 0.0f);
  /* With the cache of sampled poses the same futures come back. */
  size_t cache = mograph_prediction_cache_bytes(blob, &o, k);
  CHECK(cache > 0 || o.spread_pool == 0, "%s: no cache size", name);
  CHECK(mograph_prediction_cache_bytes(NULL, &o, k) == 0, "%s: cache size for NULL", name);
  uint8_t *big = xmalloc(need + cache);
  MographPath *cached = xmalloc(k * sizeof *cached);
  size_t found_cached = 0;
  OK(mograph_predict(blob, history, history_len, horizon, &o, big, need + cache, cached, k,
                     &found_cached));
  CHECK(found_cached == found && memcmp(cached, paths, found * sizeof *paths) == 0,
        "%s: other futures with the cache (%zu, %zu)", name, found_cached, found);
  free(cached);
  free(big);
  /* A prediction restores from the last observed pose, with no end pose. */
  const float *last = history + (observed - 1) * pose_len;
  check_paths(name, blob, paths, found, last, NULL, pose_len, &r);
  free(paths);
  free(arena);
  free(history);
}

static uint8_t *read_file(const char *path, size_t *len) {
  FILE *f = fopen(path, "rb");
  if (!f) { fprintf(stderr, "FAIL: cannot open %s\n", path); exit(1); }
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  uint8_t *b = xmalloc((size_t)n);
  if (fread(b, 1, (size_t)n, f) != (size_t)n) { fprintf(stderr, "FAIL: short read\n"); exit(1); }
  fclose(f);
  *len = (size_t)n;
  return b;
}

int main(int argc, char **argv) {
  if (argc != 3) { fprintf(stderr, "usage: %s BLOB QUERIES\n", argv[0]); return 2; }
  size_t len = 0;
  uint8_t *bytes = read_file(argv[1], &len);
  in = fopen(argv[2], "r");
  if (!in) { fprintf(stderr, "FAIL: cannot open %s\n", argv[2]); return 1; }
  printf("mograph %s, handle %zu bytes (align %zu), storage %zu bytes\n", mograph_version(),
         mograph_blob_size(), mograph_blob_align(), sizeof(MographBlobStorage));
  CHECK(mograph_blob_size() <= sizeof(MographBlobStorage), "storage too small");
  /* The library was built for this header: what a plugin checks when it loads one. */
  CHECK(mograph_abi_version() == MOGRAPH_ABI_VERSION, "ABI %u, header %u",
        (unsigned)mograph_abi_version(), (unsigned)MOGRAPH_ABI_VERSION);

  /* Error codes: every one has a message; unknown codes too. */
  for (int c = -1; c < 40; c++) {
    const char *m = mograph_error_message(c);
    CHECK(m && m[0], "no message for code %d", c);
  }

  /* A corrupted copy of the blob is refused with a blob error code, never a crash. */
  {
    MographBlobStorage storage;
    const MographBlob *h = NULL;
    uint8_t *bad = xmalloc(len);
    size_t offsets[] = {0, 9, 14, 18, 25, 100, len / 2, len - 1};
    for (size_t i = 0; i < sizeof offsets / sizeof offsets[0]; i++) {
      memcpy(bad, bytes, len);
      bad[offsets[i]] ^= 0x5a;
      MographStatus st = mograph_blob_open(bad, len, &storage, sizeof storage, &h);
      CHECK(st >= MOGRAPH_STATUS_BLOB_TOO_SHORT && st <= MOGRAPH_STATUS_BLOB_INVALID,
            "corrupted byte %zu gave %d", offsets[i], (int)st);
      if (i == 0) printf("corrupted blob: %d (%s)\n", (int)st, mograph_error_message(st));
    }
    MographStatus st = mograph_blob_open(bytes, 10, &storage, sizeof storage, &h);
    CHECK(st == MOGRAPH_STATUS_BLOB_TOO_SHORT, "truncated blob gave %d", (int)st);
    st = mograph_blob_open(bytes, len, &storage, 8, &h);
    CHECK(st == MOGRAPH_STATUS_BAD_LENGTH, "small handle memory gave %d", (int)st);
    st = mograph_blob_open(NULL, len, &storage, sizeof storage, &h);
    CHECK(st == MOGRAPH_STATUS_NULL_POINTER, "NULL bytes gave %d", (int)st);
    free(bad);
  }

  MographBlobStorage storage;
  const MographBlob *blob = NULL;
  OK(mograph_blob_open(bytes, len, &storage, sizeof storage, &blob));
  expect_word("joints");
  size_t joints = read_u();
  CHECK(mograph_blob_joints(blob) == joints, "joints %u, expected %zu",
        mograph_blob_joints(blob), joints);
  expect_word("floor");
  {
    float floor_height = read_f(); /* -1: the blob keeps its takes' heights (NaN) */
    float got = mograph_blob_floor_height(blob);
    if (floor_height < 0) CHECK(got != got, "floor height %g, expected NaN", got);
    else CHECK(got == floor_height, "floor height %g, expected %g", got, floor_height);
    float none = mograph_blob_floor_height(NULL);
    CHECK(none != none, "floor height of NULL %g, expected NaN", none);
  }
  size_t pose_len = joints * 3;
  printf("blob: %zu bytes, %u frames, %u joints, %u nodes, %.0f fps\n", len,
         mograph_blob_frames(blob), mograph_blob_joints(blob), mograph_blob_nodes(blob),
         mograph_blob_fps(blob));
  /* A character's pose as a query: a database frame as the source skeleton plays it
     (rotations and translations), through mograph_source_pose, is that frame's pose. */
  if (mograph_blob_source_joints(blob) > 0) {
    size_t s = mograph_blob_source_joints(blob), slots = mograph_blob_translation_slots(blob);
    float *rot = xmalloc(4 * s * sizeof(float)), *tr = xmalloc(3 * slots * sizeof(float));
    float *pose = xmalloc(pose_len * sizeof(float)), *db = xmalloc(pose_len * sizeof(float));
    float worst = 0;
    for (uint32_t f = 0; f < mograph_blob_frames(blob); f += 97) {
      OK(mograph_blob_frame_rotations(blob, f, rot, 4 * s, tr, 3 * slots));
      OK(mograph_source_pose(blob, rot, 4 * s, tr, 3 * slots, f, pose, pose_len));
      OK(mograph_blob_pose(blob, f, db, pose_len));
      for (size_t i = 0; i < pose_len; i++) note(&worst, fabsf(pose[i] - db[i]));
    }
    CHECK(worst < 2e-3f, "source pose of stored frames %g m from their poses", worst);
    MographStatus st = mograph_source_pose(blob, rot, 4 * s - 4, tr, 3 * slots, 0, pose, pose_len);
    CHECK(st == MOGRAPH_STATUS_BAD_POSE, "source pose of too few rotations gave %d", (int)st);
    st = mograph_blob_frame_rotations(blob, mograph_blob_frames(blob), rot, 4 * s, NULL, 0);
    CHECK(st == MOGRAPH_STATUS_OUT_OF_RANGE, "rotations past the last frame gave %d", (int)st);
    printf("source pose: stored frames within %g m of their poses\n", worst);
    free(rot); free(tr); free(pose); free(db);
  }

  expect_word("tolerance");
  tol_distance = read_f();
  tol_cost = read_f();
  tol_position = read_f();
  tol_rotation = read_f();

  char word[64];
  while (fscanf(in, "%63s", word) == 1) {
    if (!strcmp(word, "search")) run_search(blob, pose_len);
    else if (!strcmp(word, "completion")) run_completion(blob, pose_len);
    else if (!strcmp(word, "prediction")) run_prediction(blob, pose_len);
    else if (!strcmp(word, "end")) break;
    else { fprintf(stderr, "FAIL: unknown query '%s'\n", word); return 1; }
  }
  printf("worst differences: distance %g, cost %g (relative), position %g m, rotation %g\n",
         worst_distance, worst_cost, worst_position, worst_rotation);
  fclose(in);
  free(bytes);
  if (failures) { printf("FAILED (%d checks)\n", failures); return 1; }
  printf("PASS\n");
  return 0;
}
