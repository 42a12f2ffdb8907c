/* Every function with bad input: NULL, NaN, negative or zero sizes, too-small buffers, misaligned
 * or aliased buffers, overlapping imported positions, unknown enum values, a stale or
 * uninitialised config, a busy or empty simulation, truncated, corrupted, wrong-version and
 * incompatible snapshots. Each must give its status, write no output, and leave the simulation's
 * measures, positions and state hash exactly as they were.
 *
 * Output: one line per failed check on stderr, then
 *   bad_input checks C failures F
 */
#include <math.h>
#include <string.h>

#include "example.h"
#include "checks.h"

#define N 300
#define LEN (3 * N)

/* What must not change when a call is refused. */
typedef struct {
    tapsim_mc_measures measures;
    tapsim_mc_info info;
    double positions[LEN];
    size_t written;
} state;

static void snapshot(tapsim_mc *sim, state *s)
{
    memset(s, 0, sizeof *s);
    TRY(tapsim_mc_measure(sim, &s->measures));
    TRY(tapsim_mc_get_info(sim, &s->info));
    TRY(tapsim_mc_positions(sim, s->positions, LEN, &s->written));
}

static int same_bits(const double *a, const double *b, size_t n)
{
    return memcmp(a, b, n * sizeof *a) == 0;
}

static int same_state(const state *a, const state *b)
{
    const tapsim_mc_measures *x = &a->measures, *y = &b->measures;
    return a->written == b->written && same_bits(a->positions, b->positions, LEN) &&
           same_bits(&x->bulk_fraction, &y->bulk_fraction, 1) &&
           same_bits(&x->surface_height, &y->surface_height, 1) &&
           same_bits(&x->coordination, &y->coordination, 1) &&
           same_bits(&x->potential_energy, &y->potential_energy, 1) &&
           same_bits(&x->delta, &y->delta, 1) && x->trials == y->trials &&
           x->accepted == y->accepted && x->taps == y->taps && x->samples == y->samples &&
           x->operation == y->operation && x->outcome == y->outcome &&
           a->info.busy == b->info.busy && a->info.placed == b->info.placed &&
           same_bits(&a->info.delta, &b->info.delta, 1);
}

/* The simulation is as `before`. */
#define UNCHANGED(sim, before)                                                                 \
    do {                                                                                       \
        state now_;                                                                            \
        snapshot((sim), &now_);                                                                \
        CHECK(same_state((before), &now_));                                                    \
    } while (0)

static tapsim_mc_config small_config(void)
{
    tapsim_mc_config c = tapsim_mc_config_default();
    c.particles = N;
    c.box_x = 5.0;
    c.box_z = 5.0;
    return c;
}

static void statuses(void)
{
    static const tapsim_status known[] = {
        TAPSIM_OK, TAPSIM_ERR_NULL, TAPSIM_ERR_MISALIGNED, TAPSIM_ERR_CONFIG_VERSION,
        TAPSIM_ERR_UNKNOWN_ENUM, TAPSIM_ERR_PANIC, TAPSIM_ERR_POISONED, TAPSIM_ERR_BAD_HANDLE,
        TAPSIM_ERR_NOT_OWNED, TAPSIM_ERR_OUT_OF_MEMORY, TAPSIM_ERR_ALIASED,
        TAPSIM_ERR_INVALID_CONFIG, TAPSIM_ERR_BOX_TOO_SMALL, TAPSIM_ERR_STORAGE_TOO_SMALL,
        TAPSIM_ERR_CAPACITY, TAPSIM_ERR_OVERLAP, TAPSIM_ERR_OUTSIDE_BOX, TAPSIM_ERR_NOT_FINITE,
        TAPSIM_ERR_WRONG_LENGTH, TAPSIM_ERR_BUFFER_TOO_SMALL, TAPSIM_ERR_INVALID_ARGUMENT,
        TAPSIM_ERR_BUSY, TAPSIM_ERR_IDLE, TAPSIM_ERR_EMPTY, TAPSIM_ERR_GRID_TOO_LOW,
        TAPSIM_ERR_SNAPSHOT_TRUNCATED, TAPSIM_ERR_SNAPSHOT_CORRUPT, TAPSIM_ERR_SNAPSHOT_VERSION,
        TAPSIM_ERR_SNAPSHOT_INCOMPATIBLE};
    const char *unknown = tapsim_status_str(999);
    size_t i, j;
    CHECK(unknown != NULL && strcmp(unknown, "unknown tapsim status") == 0);
    CHECK(tapsim_status_str(UINT32_MAX) != NULL);
    for (i = 0; i < sizeof known / sizeof known[0]; i++) {
        const char *s = tapsim_status_str(known[i]);
        CHECK(s != NULL && strcmp(s, unknown) != 0);
        for (j = 0; j < i; j++) {
            CHECK(known[i] != known[j] && strcmp(s, tapsim_status_str(known[j])) != 0);
        }
    }
    CHECK(TAPSIM_OK == 0);
}

static void configs(void)
{
    tapsim_mc_config c, junk;
    size_t size = 12345;

    c = small_config();
    EXPECT(tapsim_mc_storage_size(NULL, &size), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_storage_size(&c, NULL), TAPSIM_ERR_NULL);
    /* Uninitialised, zeroed, stale (wrong size) and foreign (wrong magic) structs. */
    memset(&junk, 0xA5, sizeof junk);
    EXPECT(tapsim_mc_storage_size(&junk, &size), TAPSIM_ERR_CONFIG_VERSION);
    memset(&junk, 0, sizeof junk);
    EXPECT(tapsim_mc_storage_size(&junk, &size), TAPSIM_ERR_CONFIG_VERSION);
    junk = c;
    junk.struct_size -= 8;
    EXPECT(tapsim_mc_storage_size(&junk, &size), TAPSIM_ERR_CONFIG_VERSION);
    junk = c;
    junk.magic ^= 1;
    EXPECT(tapsim_mc_storage_size(&junk, &size), TAPSIM_ERR_CONFIG_VERSION);
    /* Unknown enum and flag values. */
    junk = c;
    junk.settle_rule = 2;
    EXPECT(tapsim_mc_storage_size(&junk, &size), TAPSIM_ERR_UNKNOWN_ENUM);
    junk = c;
    junk.lateral_amplitude = 99;
    EXPECT(tapsim_mc_storage_size(&junk, &size), TAPSIM_ERR_UNKNOWN_ENUM);
    junk = c;
    junk.adapt = 2;
    EXPECT(tapsim_mc_storage_size(&junk, &size), TAPSIM_ERR_UNKNOWN_ENUM);
    junk = c;
    junk.scale_intervals = UINT32_MAX;
    EXPECT(tapsim_mc_storage_size(&junk, &size), TAPSIM_ERR_UNKNOWN_ENUM);
    /* Out-of-range fields: zero, negative, NaN, infinite. */
    junk = c;
    junk.particles = 0;
    EXPECT(tapsim_mc_storage_size(&junk, &size), TAPSIM_ERR_INVALID_CONFIG);
    junk = c;
    junk.box_x = NAN;
    EXPECT(tapsim_mc_storage_size(&junk, &size), TAPSIM_ERR_INVALID_CONFIG);
    junk = c;
    junk.box_z = -5.0;
    EXPECT(tapsim_mc_storage_size(&junk, &size), TAPSIM_ERR_INVALID_CONFIG);
    junk = c;
    junk.box_x = INFINITY;
    EXPECT(tapsim_mc_storage_size(&junk, &size), TAPSIM_ERR_INVALID_CONFIG);
    junk = c;
    junk.box_x = 2.0;
    EXPECT(tapsim_mc_storage_size(&junk, &size), TAPSIM_ERR_BOX_TOO_SMALL);
    junk = c;
    junk.beta = 0.0;
    EXPECT(tapsim_mc_storage_size(&junk, &size), TAPSIM_ERR_INVALID_CONFIG);
    junk = c;
    junk.beta = NAN;
    EXPECT(tapsim_mc_storage_size(&junk, &size), TAPSIM_ERR_INVALID_CONFIG);
    junk = c;
    junk.delta_pour = -0.1;
    EXPECT(tapsim_mc_storage_size(&junk, &size), TAPSIM_ERR_INVALID_CONFIG);
    junk = c;
    junk.adapt_factor = 1.5;
    EXPECT(tapsim_mc_storage_size(&junk, &size), TAPSIM_ERR_INVALID_CONFIG);
    junk = c;
    junk.sample_interval = 0;
    EXPECT(tapsim_mc_storage_size(&junk, &size), TAPSIM_ERR_INVALID_CONFIG);
    junk = c;
    junk.pour_fraction = 0.5;
    EXPECT(tapsim_mc_storage_size(&junk, &size), TAPSIM_ERR_INVALID_CONFIG);
    junk = c;
    junk.contact_tolerance = NAN;
    EXPECT(tapsim_mc_storage_size(&junk, &size), TAPSIM_ERR_INVALID_CONFIG);
    CHECK(size == 12345); /* no refused call wrote its output */

    /* Which field is wrong. */
    {
        uint32_t field = 999;
        EXPECT(tapsim_mc_config_field(NULL, &field), TAPSIM_ERR_NULL);
        EXPECT(tapsim_mc_config_field(&c, NULL), TAPSIM_ERR_NULL);
        memset(&junk, 0xA5, sizeof junk);
        EXPECT(tapsim_mc_config_field(&junk, &field), TAPSIM_ERR_CONFIG_VERSION);
        CHECK(field == 999);
        EXPECT(tapsim_mc_config_field(&c, &field), TAPSIM_OK);
        CHECK(field == TAPSIM_FIELD_NONE);
        junk = c;
        junk.box_z = NAN;
        EXPECT(tapsim_mc_config_field(&junk, &field), TAPSIM_OK);
        CHECK(field == TAPSIM_FIELD_BOX_Z);
        CHECK(strcmp(tapsim_mc_config_field_str(field), "box_z") == 0);
        junk = c;
        junk.contact_tolerance = 2.0;
        EXPECT(tapsim_mc_config_field(&junk, &field), TAPSIM_OK);
        CHECK(field == TAPSIM_FIELD_CONTACT_TOLERANCE);
        CHECK(strcmp(tapsim_mc_config_field_str(field), "contact_tolerance") == 0);
        CHECK(strcmp(tapsim_mc_config_field_str(12345), "unknown field") == 0);
    }
    EXPECT(tapsim_mc_storage_size(&c, &size), TAPSIM_OK);
    CHECK(size > 0 && size != 12345);
}

static void creation(void)
{
    tapsim_mc_config c = small_config(), junk;
    tapsim_mc *const sentinel = (tapsim_mc *)&checks;
    tapsim_mc *sim = sentinel;
    size_t need = 0;
    double *buffer;
    uint64_t zeros[64];

    TRY(tapsim_mc_storage_size(&c, &need));
    buffer = malloc(need + 64);
    if (buffer == NULL) {
        exit(1);
    }
    memset(&junk, 0xA5, sizeof junk);
    EXPECT(tapsim_mc_init(NULL, need, &c, &sim), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_init(buffer, need, NULL, &sim), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_init(buffer, need, &c, NULL), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_init(buffer, need, &junk, &sim), TAPSIM_ERR_CONFIG_VERSION);
    EXPECT(tapsim_mc_init((char *)buffer + 4, need, &c, &sim), TAPSIM_ERR_MISALIGNED);
    EXPECT(tapsim_mc_init(buffer, 0, &c, &sim), TAPSIM_ERR_STORAGE_TOO_SMALL);
    EXPECT(tapsim_mc_init(buffer, need - 1, &c, &sim), TAPSIM_ERR_STORAGE_TOO_SMALL);
    /* The handle's own output may not lie inside the buffer it lives in. */
    EXPECT(tapsim_mc_init(buffer, need, &c, (tapsim_mc **)(void *)(buffer + 16)),
           TAPSIM_ERR_ALIASED);
    EXPECT(tapsim_mc_create(NULL, &sim), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_create(&c, NULL), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_create(&junk, &sim), TAPSIM_ERR_CONFIG_VERSION);
    CHECK(sim == sentinel);

    /* A handle that was never initialised, and destroy on caller memory. */
    memset(zeros, 0, sizeof zeros);
    EXPECT(tapsim_mc_pour((tapsim_mc *)(void *)zeros, NULL), TAPSIM_ERR_BAD_HANDLE);
    EXPECT(tapsim_mc_destroy((tapsim_mc *)(void *)zeros), TAPSIM_ERR_BAD_HANDLE);
    {
        uint64_t hash = 5;
        uint8_t bytes[8] = {0};
        EXPECT(tapsim_mc_state_hash((tapsim_mc *)(void *)zeros, &hash), TAPSIM_ERR_BAD_HANDLE);
        EXPECT(tapsim_mc_snapshot_size((tapsim_mc *)(void *)zeros, &need), TAPSIM_ERR_BAD_HANDLE);
        EXPECT(tapsim_mc_snapshot_write((tapsim_mc *)(void *)zeros, bytes, 8, &need),
               TAPSIM_ERR_BAD_HANDLE);
        EXPECT(tapsim_mc_snapshot_read((tapsim_mc *)(void *)zeros, bytes, 8),
               TAPSIM_ERR_BAD_HANDLE);
        CHECK(hash == 5);
    }
    EXPECT(tapsim_mc_destroy(NULL), TAPSIM_OK);
    EXPECT(tapsim_mc_init(buffer, need + 64, &c, &sim), TAPSIM_OK);
    CHECK(sim != sentinel && sim != NULL);
    EXPECT(tapsim_mc_destroy(sim), TAPSIM_ERR_NOT_OWNED);
    EXPECT(tapsim_mc_pour(sim, NULL), TAPSIM_OK);
    {
        /* A memcpy of the buffer is not a second simulation: the handle knows its address. */
        char *copy = malloc(need + 64);
        tapsim_mc *twin;
        uint64_t before = 0, after = 1, other = 7;
        if (copy == NULL) {
            exit(1);
        }
        memcpy(copy, buffer, need + 64);
        twin = (tapsim_mc *)(void *)(copy + ((char *)sim - (char *)buffer));
        TRY(tapsim_mc_state_hash(sim, &before));
        EXPECT(tapsim_mc_state_hash(twin, &other), TAPSIM_ERR_BAD_HANDLE);
        EXPECT(tapsim_mc_tap(twin, TAPSIM_TAP_LIFT, 0.25, NULL), TAPSIM_ERR_BAD_HANDLE);
        EXPECT(tapsim_mc_destroy(twin), TAPSIM_ERR_BAD_HANDLE);
        TRY(tapsim_mc_state_hash(sim, &after));
        CHECK(before == after && other == 7);
        free(copy);
    }
    free(buffer);
}

static void null_handles(void)
{
    tapsim_mc_progress p;
    tapsim_mc_measures m;
    tapsim_mc_info info;
    tapsim_mc_config c;
    double out[8];
    size_t n;
    EXPECT(tapsim_mc_begin_pour(NULL, &p), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_begin_tap(NULL, TAPSIM_TAP_LIFT, 0.25, &p), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_advance(NULL, 100, &p), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_cancel(NULL), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_pour(NULL, &p), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_tap(NULL, TAPSIM_TAP_LIFT, 0.25, &p), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_begin_settle(NULL, &p), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_settle(NULL, &p), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_measure(NULL, &m), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_profile_len(NULL, 0.1, &n), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_profile(NULL, 0.1, out, 8, &n), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_positions(NULL, out, 8, &n), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_set_positions(NULL, out, 8), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_get_info(NULL, &info), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_get_config(NULL, &c), TAPSIM_ERR_NULL);
    {
        uint64_t hash = 0;
        uint8_t bytes[8] = {0};
        EXPECT(tapsim_mc_state_hash(NULL, &hash), TAPSIM_ERR_NULL);
        EXPECT(tapsim_mc_snapshot_size(NULL, &n), TAPSIM_ERR_NULL);
        EXPECT(tapsim_mc_snapshot_write(NULL, bytes, sizeof bytes, &n), TAPSIM_ERR_NULL);
        EXPECT(tapsim_mc_snapshot_read(NULL, bytes, sizeof bytes), TAPSIM_ERR_NULL);
        CHECK(hash == 0);
    }
}

/* A simulation with no bed yet, and one busy with a pour. */
static void empty_and_busy(void)
{
    tapsim_mc_config c = small_config();
    tapsim_mc *sim = NULL;
    tapsim_mc_progress p;
    tapsim_mc_measures m;
    tapsim_mc_info info;
    static double pos[LEN];
    size_t n = 777;

    TRY(tapsim_mc_create(&c, &sim));
    EXPECT(tapsim_mc_measure(sim, &m), TAPSIM_ERR_EMPTY);
    EXPECT(tapsim_mc_begin_tap(sim, TAPSIM_TAP_LIFT, 0.25, &p), TAPSIM_ERR_EMPTY);
    EXPECT(tapsim_mc_tap(sim, TAPSIM_TAP_LIFT, 0.25, &p), TAPSIM_ERR_EMPTY);
    EXPECT(tapsim_mc_begin_settle(sim, &p), TAPSIM_ERR_EMPTY);
    EXPECT(tapsim_mc_settle(sim, &p), TAPSIM_ERR_EMPTY);
    EXPECT(tapsim_mc_advance(sim, 100, &p), TAPSIM_ERR_IDLE);
    EXPECT(tapsim_mc_profile_len(sim, 0.1, &n), TAPSIM_ERR_EMPTY);
    CHECK(n == 777);
    EXPECT(tapsim_mc_positions(sim, pos, LEN, &n), TAPSIM_OK);
    CHECK(n == 0);

    EXPECT(tapsim_mc_begin_pour(sim, &p), TAPSIM_OK);
    CHECK(p.done == 0 && p.operation == TAPSIM_OPERATION_POUR);
    EXPECT(tapsim_mc_advance(sim, 10, &p), TAPSIM_OK);
    CHECK(p.used == 10 && p.placed == 10 && p.done == 0);
    EXPECT(tapsim_mc_begin_pour(sim, &p), TAPSIM_ERR_BUSY);
    EXPECT(tapsim_mc_pour(sim, &p), TAPSIM_ERR_BUSY);
    EXPECT(tapsim_mc_begin_tap(sim, TAPSIM_TAP_LIFT, 0.25, &p), TAPSIM_ERR_BUSY);
    EXPECT(tapsim_mc_begin_settle(sim, &p), TAPSIM_ERR_BUSY);
    EXPECT(tapsim_mc_set_positions(sim, pos, LEN), TAPSIM_ERR_BUSY);
    EXPECT(tapsim_mc_measure(sim, &m), TAPSIM_ERR_EMPTY);
    EXPECT(tapsim_mc_get_info(sim, &info), TAPSIM_OK);
    CHECK(info.busy == 1 && info.placed == 10 && info.particles == N);
    EXPECT(tapsim_mc_cancel(sim), TAPSIM_OK);
    EXPECT(tapsim_mc_advance(sim, 10, &p), TAPSIM_ERR_IDLE);
    EXPECT(tapsim_mc_get_info(sim, &info), TAPSIM_OK);
    CHECK(info.busy == 0);
    TRY(tapsim_mc_destroy(sim));
}

/* Refusals on a poured bed: each leaves it exactly as it was. */
static void refusals(tapsim_mc *sim)
{
    static state before;
    static double pos[LEN], out[LEN + 3];
    tapsim_mc_progress p, p_keep;
    tapsim_mc_measures m;
    tapsim_mc_info info;
    size_t n = 4242, bins = 0, k;
    double saved;
    unsigned char bytes[64];

    snapshot(sim, &before);
    CHECK(before.written == LEN);
    memcpy(pos, before.positions, sizeof pos);
    memset(&p, 0x5A, sizeof p);
    p_keep = p;

    /* Taps: unknown kind; zero, negative, NaN, infinite, too-large amounts. */
    EXPECT(tapsim_mc_begin_tap(sim, 2, 0.25, &p), TAPSIM_ERR_UNKNOWN_ENUM);
    EXPECT(tapsim_mc_tap(sim, UINT32_MAX, 0.25, &p), TAPSIM_ERR_UNKNOWN_ENUM);
    EXPECT(tapsim_mc_begin_tap(sim, TAPSIM_TAP_LIFT, 0.0, &p), TAPSIM_ERR_INVALID_ARGUMENT);
    EXPECT(tapsim_mc_begin_tap(sim, TAPSIM_TAP_LIFT, -0.25, &p), TAPSIM_ERR_INVALID_ARGUMENT);
    EXPECT(tapsim_mc_begin_tap(sim, TAPSIM_TAP_LIFT, NAN, &p), TAPSIM_ERR_INVALID_ARGUMENT);
    EXPECT(tapsim_mc_tap(sim, TAPSIM_TAP_LIFT, INFINITY, &p), TAPSIM_ERR_INVALID_ARGUMENT);
    EXPECT(tapsim_mc_tap(sim, TAPSIM_TAP_DILATE, 1.0, &p), TAPSIM_ERR_INVALID_ARGUMENT);
    EXPECT(tapsim_mc_tap(sim, TAPSIM_TAP_DILATE, 0.5, &p), TAPSIM_ERR_INVALID_ARGUMENT);
    EXPECT(tapsim_mc_tap(sim, TAPSIM_TAP_LIFT, 1000.0, &p), TAPSIM_ERR_GRID_TOO_LOW);
    EXPECT(tapsim_mc_tap(sim, TAPSIM_TAP_DILATE, 50.0, &p), TAPSIM_ERR_GRID_TOO_LOW);
    EXPECT(tapsim_mc_advance(sim, 0, &p), TAPSIM_ERR_INVALID_ARGUMENT);
    EXPECT(tapsim_mc_advance(sim, 100, &p), TAPSIM_ERR_IDLE);
    CHECK(memcmp(&p, &p_keep, sizeof p) == 0);
    UNCHANGED(sim, &before);

    /* Outputs: NULL, inside the simulation's own storage. */
    EXPECT(tapsim_mc_measure(sim, NULL), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_get_info(sim, NULL), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_get_config(sim, NULL), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_measure(sim, (tapsim_mc_measures *)(void *)sim), TAPSIM_ERR_ALIASED);
    EXPECT(tapsim_mc_get_info(sim, (tapsim_mc_info *)(void *)sim), TAPSIM_ERR_ALIASED);
    EXPECT(tapsim_mc_begin_pour(sim, (tapsim_mc_progress *)(void *)sim), TAPSIM_ERR_ALIASED);
    UNCHANGED(sim, &before);

    /* Profile: bad bin widths, NULL, zero and too-small lengths, misaligned buffer. */
    EXPECT(tapsim_mc_profile_len(sim, 0.05, &bins), TAPSIM_OK);
    CHECK(bins > 1 && bins < LEN);
    for (k = 0; k < LEN + 3; k++) {
        out[k] = -7.0;
    }
    EXPECT(tapsim_mc_profile(sim, 0.0, out, LEN, &n), TAPSIM_ERR_INVALID_ARGUMENT);
    EXPECT(tapsim_mc_profile(sim, -0.05, out, LEN, &n), TAPSIM_ERR_INVALID_ARGUMENT);
    EXPECT(tapsim_mc_profile(sim, NAN, out, LEN, &n), TAPSIM_ERR_INVALID_ARGUMENT);
    EXPECT(tapsim_mc_profile(sim, INFINITY, out, LEN, &n), TAPSIM_ERR_INVALID_ARGUMENT);
    EXPECT(tapsim_mc_profile(sim, 1e-300, out, LEN, &n), TAPSIM_ERR_INVALID_ARGUMENT);
    EXPECT(tapsim_mc_profile_len(sim, -1.0, &n), TAPSIM_ERR_INVALID_ARGUMENT);
    EXPECT(tapsim_mc_profile_len(sim, 0.05, NULL), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_profile(sim, 0.05, NULL, LEN, &n), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_profile(sim, 0.05, out, LEN, NULL), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_profile(sim, 0.05, out, 0, &n), TAPSIM_ERR_BUFFER_TOO_SMALL);
    EXPECT(tapsim_mc_profile(sim, 0.05, out, bins - 1, &n), TAPSIM_ERR_BUFFER_TOO_SMALL);
    EXPECT(tapsim_mc_profile(sim, 0.05, (double *)(void *)(bytes + 1), 4, &n),
           TAPSIM_ERR_MISALIGNED);
    for (k = 0; k < LEN + 3; k++) {
        CHECK(out[k] == -7.0);
    }
    CHECK(n == 4242);

    /* Positions out: NULL, too small. */
    EXPECT(tapsim_mc_positions(sim, NULL, LEN, &n), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_positions(sim, out, LEN, NULL), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_positions(sim, out, 0, &n), TAPSIM_ERR_BUFFER_TOO_SMALL);
    EXPECT(tapsim_mc_positions(sim, out, LEN - 1, &n), TAPSIM_ERR_BUFFER_TOO_SMALL);
    /* "Negative" lengths: (size_t)-1 and friends cannot be addressed. */
    EXPECT(tapsim_mc_positions(sim, out, (size_t)-1, &n), TAPSIM_ERR_INVALID_ARGUMENT);
    EXPECT(tapsim_mc_profile(sim, 0.05, out, (size_t)-3, &n), TAPSIM_ERR_INVALID_ARGUMENT);
    EXPECT(tapsim_mc_set_positions(sim, pos, (size_t)-3), TAPSIM_ERR_INVALID_ARGUMENT);
    CHECK(out[0] == -7.0 && out[LEN - 2] == -7.0 && n == 4242);
    UNCHANGED(sim, &before);

    /* Positions in: NULL, wrong lengths, NaN, outside the box, overlapping spheres. */
    EXPECT(tapsim_mc_set_positions(sim, NULL, LEN), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_set_positions(sim, pos, 0), TAPSIM_ERR_WRONG_LENGTH);
    EXPECT(tapsim_mc_set_positions(sim, pos, LEN - 1), TAPSIM_ERR_WRONG_LENGTH);
    EXPECT(tapsim_mc_set_positions(sim, pos, LEN - 3), TAPSIM_ERR_WRONG_LENGTH);
    EXPECT(tapsim_mc_set_positions(sim, out, LEN + 3), TAPSIM_ERR_WRONG_LENGTH);
    EXPECT(tapsim_mc_set_positions(sim, (const double *)(const void *)sim, LEN),
           TAPSIM_ERR_ALIASED);
    saved = pos[4];
    pos[4] = NAN;
    EXPECT(tapsim_mc_set_positions(sim, pos, LEN), TAPSIM_ERR_NOT_FINITE);
    pos[4] = INFINITY;
    EXPECT(tapsim_mc_set_positions(sim, pos, LEN), TAPSIM_ERR_NOT_FINITE);
    pos[4] = 0.2; /* y of sphere 1 below the floor (y < d/2) */
    EXPECT(tapsim_mc_set_positions(sim, pos, LEN), TAPSIM_ERR_OUTSIDE_BOX);
    pos[4] = 1e300; /* finite, but above the height limit of every center (2^20 d) */
    EXPECT(tapsim_mc_set_positions(sim, pos, LEN), TAPSIM_ERR_OUTSIDE_BOX);
    pos[4] = 1048576.5;
    EXPECT(tapsim_mc_set_positions(sim, pos, LEN), TAPSIM_ERR_OUTSIDE_BOX);
    pos[4] = saved;
    saved = pos[3];
    pos[3] = -0.5; /* x of sphere 1 outside [0, box_x) */
    EXPECT(tapsim_mc_set_positions(sim, pos, LEN), TAPSIM_ERR_OUTSIDE_BOX);
    pos[3] = 5.0;
    EXPECT(tapsim_mc_set_positions(sim, pos, LEN), TAPSIM_ERR_OUTSIDE_BOX);
    pos[3] = saved;
    /* Sphere 1 a quarter diameter from sphere 0. */
    memcpy(&pos[3], &pos[0], 3 * sizeof pos[0]);
    pos[4] += 0.25;
    EXPECT(tapsim_mc_set_positions(sim, pos, LEN), TAPSIM_ERR_OVERLAP);
    memcpy(pos, before.positions, sizeof pos);
    UNCHANGED(sim, &before);

    /* The same bed imported back is accepted, and the state's measures stay the same. */
    EXPECT(tapsim_mc_set_positions(sim, pos, LEN), TAPSIM_OK);
    EXPECT(tapsim_mc_measure(sim, &m), TAPSIM_OK);
    CHECK(same_bits(&m.bulk_fraction, &before.measures.bulk_fraction, 1));
    EXPECT(tapsim_mc_get_info(sim, &info), TAPSIM_OK);
    CHECK(info.particles == N && info.placed == N && info.busy == 0);
    /* Still works after all of that. */
    EXPECT(tapsim_mc_tap(sim, TAPSIM_TAP_LIFT, 0.25, &p), TAPSIM_OK);
    CHECK(p.done == 1 && p.outcome == TAPSIM_OUTCOME_CONVERGED);
}

/* A snapshot of `N` spheres: 204 + 24 N bytes (the layout in the kernel's docs). */
#define SNAPSHOT_BYTES (204 + 24 * N)
/* Header offsets of the snapshot format (kernel/src/snapshot.rs). */
#define AT_VERSION 8
#define AT_ENGINE 12
#define AT_PAYLOAD_LEN 16

/* The snapshot `bytes` (`len`) is refused with `want`, and `sim` keeps its hash and state. */
static void refused_snapshot(tapsim_mc *sim, const state *before, uint64_t hash,
                             const uint8_t *bytes, size_t len, tapsim_status want)
{
    uint64_t now = 0;
    EXPECT(tapsim_mc_snapshot_read(sim, bytes, len), want);
    EXPECT(tapsim_mc_state_hash(sim, &now), TAPSIM_OK);
    CHECK(now == hash);
    UNCHANGED(sim, before);
}

/* The state hash and snapshots of a poured, idle bed: every refusal leaves it as it was. */
static void snapshots(tapsim_mc *sim)
{
    static state before;
    static uint8_t snap[SNAPSHOT_BYTES + 16], bad[SNAPSHOT_BYTES + 16], other_snap[SNAPSHOT_BYTES];
    tapsim_mc_config c = small_config(), junk;
    tapsim_mc *other = NULL;
    tapsim_mc_progress p;
    tapsim_mc_info info;
    uint64_t hash = 0, hash2 = 0, keep_hash = 777;
    size_t size = 4242, max = 4242, written = 4242, i, wrong_status = 0, moved = 0;
    unsigned char bytes[64];
    uint32_t version = 2;

    snapshot(sim, &before);
    /* The largest snapshot, from the configuration alone. */
    memset(&junk, 0xA5, sizeof junk);
    EXPECT(tapsim_mc_snapshot_max_size(NULL, &max), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_snapshot_max_size(&c, NULL), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_snapshot_max_size(&junk, &max), TAPSIM_ERR_CONFIG_VERSION);
    EXPECT(tapsim_mc_snapshot_max_size(&c, (size_t *)(void *)(bytes + 1)), TAPSIM_ERR_MISALIGNED);
    junk = c;
    junk.particles = 0;
    EXPECT(tapsim_mc_snapshot_max_size(&junk, &max), TAPSIM_ERR_INVALID_CONFIG);
    junk = c;
    junk.box_x = 2.0;
    EXPECT(tapsim_mc_snapshot_max_size(&junk, &max), TAPSIM_ERR_BOX_TOO_SMALL);
    junk = c;
    junk.lateral_amplitude = 7;
    EXPECT(tapsim_mc_snapshot_max_size(&junk, &max), TAPSIM_ERR_UNKNOWN_ENUM);
    CHECK(max == 4242);
    EXPECT(tapsim_mc_snapshot_max_size(&c, &max), TAPSIM_OK);
    CHECK(max == SNAPSHOT_BYTES);

    /* Hash and size: NULL, misaligned and aliased outputs. */
    EXPECT(tapsim_mc_state_hash(sim, NULL), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_state_hash(sim, (uint64_t *)(void *)(bytes + 1)), TAPSIM_ERR_MISALIGNED);
    EXPECT(tapsim_mc_state_hash(sim, (uint64_t *)(void *)sim), TAPSIM_ERR_ALIASED);
    EXPECT(tapsim_mc_snapshot_size(sim, NULL), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_snapshot_size(sim, (size_t *)(void *)(bytes + 1)), TAPSIM_ERR_MISALIGNED);
    EXPECT(tapsim_mc_snapshot_size(sim, (size_t *)(void *)sim), TAPSIM_ERR_ALIASED);
    UNCHANGED(sim, &before);
    EXPECT(tapsim_mc_state_hash(sim, &hash), TAPSIM_OK);
    EXPECT(tapsim_mc_state_hash(sim, &hash2), TAPSIM_OK);
    CHECK(hash == hash2);
    EXPECT(tapsim_mc_snapshot_size(sim, &size), TAPSIM_OK);
    CHECK(size == SNAPSHOT_BYTES);

    /* Write: NULL, too small, unaddressable, aliased; nothing written. */
    memset(snap, 0xEE, sizeof snap);
    EXPECT(tapsim_mc_snapshot_write(sim, NULL, sizeof snap, &written), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_snapshot_write(sim, snap, sizeof snap, NULL), TAPSIM_ERR_NULL);
    EXPECT(tapsim_mc_snapshot_write(sim, snap, 0, &written), TAPSIM_ERR_BUFFER_TOO_SMALL);
    EXPECT(tapsim_mc_snapshot_write(sim, snap, 32, &written), TAPSIM_ERR_BUFFER_TOO_SMALL);
    EXPECT(tapsim_mc_snapshot_write(sim, snap, size - 1, &written), TAPSIM_ERR_BUFFER_TOO_SMALL);
    EXPECT(tapsim_mc_snapshot_write(sim, snap, (size_t)-1, &written),
           TAPSIM_ERR_INVALID_ARGUMENT);
    EXPECT(tapsim_mc_snapshot_write(sim, (uint8_t *)(void *)sim, size, &written),
           TAPSIM_ERR_ALIASED);
    EXPECT(tapsim_mc_snapshot_write(sim, snap, size, (size_t *)(void *)(bytes + 1)),
           TAPSIM_ERR_MISALIGNED);
    EXPECT(tapsim_mc_snapshot_write(sim, snap, size, (size_t *)(void *)sim), TAPSIM_ERR_ALIASED);
    for (i = 0; i < sizeof snap && snap[i] == 0xEE; i++) {
    }
    CHECK(i == sizeof snap && written == 4242);
    UNCHANGED(sim, &before);
    /* A larger buffer than needed is fine; exactly `size` bytes are written. */
    EXPECT(tapsim_mc_snapshot_write(sim, snap, sizeof snap, &written), TAPSIM_OK);
    CHECK(written == size && snap[size] == 0xEE);
    EXPECT(tapsim_mc_state_hash(sim, &hash2), TAPSIM_OK);
    CHECK(hash2 == hash); /* writing changes nothing */

    /* Read: NULL, unaddressable, aliased. */
    refused_snapshot(sim, &before, hash, NULL, size, TAPSIM_ERR_NULL);
    refused_snapshot(sim, &before, hash, snap, (size_t)-1, TAPSIM_ERR_INVALID_ARGUMENT);
    refused_snapshot(sim, &before, hash, (const uint8_t *)(const void *)sim, size,
                     TAPSIM_ERR_ALIASED);

    /* Truncated at every length, and one byte too long. */
    for (i = 0; i < size; i++) {
        keep_hash = 0;
        if (tapsim_mc_snapshot_read(sim, snap, i) != TAPSIM_ERR_SNAPSHOT_TRUNCATED ||
            tapsim_mc_state_hash(sim, &keep_hash) != TAPSIM_OK || keep_hash != hash) {
            wrong_status++;
        }
    }
    CHECK(wrong_status == 0);
    refused_snapshot(sim, &before, hash, snap, 1, TAPSIM_ERR_SNAPSHOT_TRUNCATED);
    refused_snapshot(sim, &before, hash, snap, size - 1, TAPSIM_ERR_SNAPSHOT_TRUNCATED);
    refused_snapshot(sim, &before, hash, snap, size + 1, TAPSIM_ERR_SNAPSHOT_CORRUPT);

    /* Every single flipped byte is refused with a snapshot status (which one depends on the
     * field: the version's bytes give VERSION, the engine's INCOMPATIBLE, the length's TRUNCATED
     * or CORRUPT, anything else CORRUPT), and the state hash stays. */
    wrong_status = 0;
    for (i = 0; i < size; i++) {
        tapsim_status got;
        memcpy(bad, snap, size);
        bad[i] ^= (uint8_t)(1u << (i % 8));
        got = tapsim_mc_snapshot_read(sim, bad, size);
        keep_hash = 0;
        if (tapsim_mc_state_hash(sim, &keep_hash) != TAPSIM_OK || keep_hash != hash) {
            moved++;
        }
        if (i >= AT_VERSION && i < AT_VERSION + 4) {
            wrong_status += got != TAPSIM_ERR_SNAPSHOT_VERSION;
        } else if (i >= AT_ENGINE && i < AT_ENGINE + 4) {
            wrong_status += got != TAPSIM_ERR_SNAPSHOT_INCOMPATIBLE;
        } else if (i >= AT_PAYLOAD_LEN && i < AT_PAYLOAD_LEN + 8) {
            wrong_status +=
                got != TAPSIM_ERR_SNAPSHOT_TRUNCATED && got != TAPSIM_ERR_SNAPSHOT_CORRUPT;
        } else {
            wrong_status += got != TAPSIM_ERR_SNAPSHOT_CORRUPT;
        }
    }
    CHECK(wrong_status == 0 && moved == 0);
    UNCHANGED(sim, &before);
    /* Explicitly: a bad magic, a later format version, zeroed bytes. */
    memcpy(bad, snap, size);
    bad[0] = 'X';
    refused_snapshot(sim, &before, hash, bad, size, TAPSIM_ERR_SNAPSHOT_CORRUPT);
    memcpy(bad, snap, size);
    memcpy(bad + AT_VERSION, &version, sizeof version); /* little-endian hosts: version 2 */
    refused_snapshot(sim, &before, hash, bad, size, TAPSIM_ERR_SNAPSHOT_VERSION);
    memset(bad, 0, size);
    refused_snapshot(sim, &before, hash, bad, size, TAPSIM_ERR_SNAPSHOT_CORRUPT);

    /* Incompatible: an intact snapshot of another configuration, both ways. */
    junk = c;
    junk.delta_tap *= 0.5;
    TRY(tapsim_mc_create(&junk, &other));
    TRY(tapsim_mc_pour(other, NULL));
    EXPECT(tapsim_mc_snapshot_write(other, other_snap, sizeof other_snap, &written), TAPSIM_OK);
    refused_snapshot(sim, &before, hash, other_snap, written, TAPSIM_ERR_SNAPSHOT_INCOMPATIBLE);
    EXPECT(tapsim_mc_state_hash(other, &hash2), TAPSIM_OK);
    EXPECT(tapsim_mc_snapshot_read(other, snap, size), TAPSIM_ERR_SNAPSHOT_INCOMPATIBLE);
    EXPECT(tapsim_mc_state_hash(other, &keep_hash), TAPSIM_OK);
    CHECK(keep_hash == hash2);
    TRY(tapsim_mc_destroy(other));
    /* Another particle count. */
    junk = c;
    junk.particles = N - 1;
    TRY(tapsim_mc_create(&junk, &other));
    EXPECT(tapsim_mc_snapshot_read(other, snap, size), TAPSIM_ERR_SNAPSHOT_INCOMPATIBLE);
    TRY(tapsim_mc_destroy(other));

    /* The valid snapshot restores the state: after a tap, and over a tap in progress. */
    TRY(tapsim_mc_tap(sim, TAPSIM_TAP_LIFT, 0.25, &p));
    EXPECT(tapsim_mc_state_hash(sim, &hash2), TAPSIM_OK);
    CHECK(hash2 != hash);
    EXPECT(tapsim_mc_snapshot_read(sim, snap, size), TAPSIM_OK);
    EXPECT(tapsim_mc_state_hash(sim, &hash2), TAPSIM_OK);
    CHECK(hash2 == hash);
    UNCHANGED(sim, &before);
    TRY(tapsim_mc_begin_tap(sim, TAPSIM_TAP_LIFT, 0.25, &p));
    TRY(tapsim_mc_advance(sim, 1000, &p));
    EXPECT(tapsim_mc_snapshot_read(sim, snap, size), TAPSIM_OK);
    EXPECT(tapsim_mc_get_info(sim, &info), TAPSIM_OK);
    CHECK(info.busy == 0);
    EXPECT(tapsim_mc_state_hash(sim, &hash2), TAPSIM_OK);
    CHECK(hash2 == hash);
    UNCHANGED(sim, &before);
}

int main(void)
{
    tapsim_mc_config c = small_config();
    tapsim_mc *sim = NULL;

    check_version();
    statuses();
    configs();
    creation();
    null_handles();
    empty_and_busy();
    TRY(tapsim_mc_create(&c, &sim));
    TRY(tapsim_mc_pour(sim, NULL));
    refusals(sim);
    snapshots(sim);
    {
        /* A settle of the bed as it is: accepted on a poured bed, and said so in the progress. */
        tapsim_mc_progress p;
        TRY(tapsim_mc_settle(sim, &p));
        CHECK(p.operation == TAPSIM_OPERATION_SETTLE && p.done == 1);
        CHECK(p.outcome == TAPSIM_OUTCOME_CONVERGED);
    }
    TRY(tapsim_mc_destroy(sim));
    printf("bad_input checks %u failures %u\n", checks, failures);
    return failures == 0 ? 0 : 1;
}
