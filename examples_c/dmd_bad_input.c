/* Every tapsim_dmd_* function with bad input: NULL, a stale or foreign config, out-of-range
 * fields, too-small, misaligned or aliased buffers, a foreign (MC) handle, unknown enum values,
 * an empty, idle or busy simulation, bad imported states, and truncated, corrupted, wrong-version,
 * foreign-engine and incompatible snapshots, explicit taps with bad parameters, and host floor
 * paths with bad tables (NULL, too short, NaN, infinite or out-of-range rows) or callbacks (NULL,
 * refusing, non-finite, out-of-range or unwritten outputs, calling back into their own
 * simulation), or called when no path runs. Each must give its status and
 * leave the simulation's state hash exactly as it was (a callback refusing mid-call: exactly as
 * after the steps before).
 *
 * Output: one line per failed check on stderr, then
 *   dmd_bad_input checks C failures F
 */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "example.h"
#include "checks.h"

#define N 60
#define LEN (3 * N)

static uint64_t hash_of(tapsim_dmd *sim)
{
    uint64_t h = 0;
    TRY(tapsim_dmd_state_hash(sim, &h));
    return h;
}

/* The simulation's state hash is still `before`. */
#define UNCHANGED(sim, before) CHECK(hash_of(sim) == (before))

static tapsim_dmd_config small_config(void)
{
    tapsim_dmd_config c = tapsim_dmd_config_default();
    c.particles = N;
    c.box_x = c.box_z = 4.0;
    return c;
}

static void configs(void)
{
    tapsim_dmd_config c = small_config(), bad;
    tapsim_mc_config mc = tapsim_mc_config_default();
    size_t size = 0;
    uint32_t field = 99;
    struct {
        double *value;
        double x;
        uint32_t field;
    } fields[6];
    int k;

    EXPECT(tapsim_dmd_storage_size(NULL, &size), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_storage_size(&c, NULL), TAPSIM_ERR_NULL);
    bad = c;
    bad.struct_size -= 8;
    EXPECT(tapsim_dmd_storage_size(&bad, &size), TAPSIM_ERR_CONFIG_VERSION);
    bad = c;
    bad.magic ^= 1;
    EXPECT(tapsim_dmd_storage_size(&bad, &size), TAPSIM_ERR_CONFIG_VERSION);
    /* An MC config is not a DMD config. */
    EXPECT(tapsim_dmd_storage_size((const tapsim_dmd_config *)(const void *)&mc, &size),
           TAPSIM_ERR_CONFIG_VERSION);
    EXPECT(tapsim_dmd_snapshot_max_size(&bad, &size), TAPSIM_ERR_CONFIG_VERSION);
    CHECK(size == 0);

    bad = c;
    bad.particles = 0;
    EXPECT(tapsim_dmd_storage_size(&bad, &size), TAPSIM_ERR_INVALID_CONFIG);
    EXPECT(tapsim_dmd_config_field(&bad, &field), TAPSIM_OK);
    CHECK(field == TAPSIM_FIELD_PARTICLES);
    bad = c;
    bad.contact_capacity = 65;
    EXPECT(tapsim_dmd_config_field(&bad, &field), TAPSIM_OK);
    CHECK(field == TAPSIM_FIELD_CONTACT_CAPACITY);

    fields[0].value = &bad.restitution, fields[0].x = 1.5, fields[0].field = TAPSIM_FIELD_RESTITUTION;
    fields[1].value = &bad.time_step, fields[1].x = 1.0, fields[1].field = TAPSIM_FIELD_TIME_STEP;
    fields[2].value = &bad.tap_duration, fields[2].x = 0.0, fields[2].field = TAPSIM_FIELD_TAP_DURATION;
    fields[3].value = &bad.diameter, fields[3].x = NAN, fields[3].field = TAPSIM_FIELD_DIAMETER;
    fields[4].value = &bad.friction, fields[4].x = -0.1, fields[4].field = TAPSIM_FIELD_FRICTION;
    fields[5].value = &bad.skin, fields[5].x = 2.0, fields[5].field = TAPSIM_FIELD_SKIN;
    for (k = 0; k < 6; k++) {
        tapsim_dmd *sim = NULL;
        bad = c;
        *fields[k].value = fields[k].x;
        EXPECT(tapsim_dmd_create(&bad, &sim), TAPSIM_ERR_INVALID_CONFIG);
        CHECK(sim == NULL);
        EXPECT(tapsim_dmd_config_field(&bad, &field), TAPSIM_OK);
        CHECK(field == fields[k].field);
    }
    EXPECT(tapsim_dmd_config_field(&c, &field), TAPSIM_OK);
    CHECK(field == TAPSIM_FIELD_NONE);
}

static void creation(void)
{
    tapsim_dmd_config c = small_config();
    size_t need = 0;
    uint64_t *buffer;
    tapsim_dmd *sim = NULL, *inside = NULL;

    TRY(tapsim_dmd_storage_size(&c, &need));
    buffer = malloc(need + 16);
    if (buffer == NULL) {
        exit(1);
    }
    EXPECT(tapsim_dmd_init(NULL, need, &c, &sim), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_init((char *)buffer + 4, need, &c, &sim), TAPSIM_ERR_MISALIGNED);
    EXPECT(tapsim_dmd_init(buffer, need - 1, &c, &sim), TAPSIM_ERR_STORAGE_TOO_SMALL);
    EXPECT(tapsim_dmd_init(buffer, need, &c, (tapsim_dmd **)(void *)(buffer + 4)),
           TAPSIM_ERR_ALIASED);
    EXPECT(tapsim_dmd_init(buffer, need, &c, NULL), TAPSIM_ERR_NULL);
    CHECK(sim == NULL);
    TRY(tapsim_dmd_init(buffer, need, &c, &inside));
    EXPECT(tapsim_dmd_destroy(inside), TAPSIM_ERR_NOT_OWNED);
    {
        /* Outputs inside the simulation's own buffer are refused. */
        uint64_t *h = buffer + need / 16;
        double y = 0.0;
        EXPECT(tapsim_dmd_state_hash(inside, h), TAPSIM_ERR_ALIASED);
        EXPECT(tapsim_dmd_tap_floor(inside, 1e-3, 0.05, 0.1, 1, (double *)(void *)h, &y),
               TAPSIM_ERR_ALIASED);
        EXPECT(tapsim_dmd_tap_floor(inside, 1e-3, 0.05, 0.1, 1, &y, (double *)(void *)h),
               TAPSIM_ERR_ALIASED);
        EXPECT(tapsim_dmd_advance_path_table(inside, 1, (const double *)(const void *)h, 1, NULL),
               TAPSIM_ERR_ALIASED);
        EXPECT(tapsim_dmd_begin_path(inside, 1, (tapsim_dmd_progress *)(void *)h),
               TAPSIM_ERR_ALIASED);
        CHECK(y == 0.0);
    }
    free(buffer);
    EXPECT(tapsim_dmd_create(&c, NULL), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_destroy(NULL), TAPSIM_OK);
}

static void null_and_foreign_handles(void)
{
    tapsim_mc_config mc_config = tapsim_mc_config_default();
    tapsim_mc *mc = NULL;
    tapsim_dmd *foreign;
    tapsim_dmd_progress p;
    tapsim_dmd_measures m;
    uint64_t h;
    size_t n;
    double out[LEN];
    unsigned char bytes[64];

    EXPECT(tapsim_dmd_begin_pour(NULL, &p), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_begin_tap(NULL, &p), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_begin_run(NULL, 5, &p), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_advance(NULL, 5, &p), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_cancel(NULL), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_pour(NULL, &p), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_tap(NULL, &p), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_measure(NULL, &m), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_profile_len(NULL, 0.1, &n), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_profile(NULL, 0.1, out, LEN, &n), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_get_vectors(NULL, TAPSIM_DMD_POSITIONS, out, LEN, &n), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_set_state(NULL, out, out, out, LEN), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_set_velocities(NULL, out, out, LEN), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_state_hash(NULL, &h), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_snapshot_size(NULL, &n), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_snapshot_write(NULL, bytes, sizeof bytes, &n), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_snapshot_read(NULL, bytes, sizeof bytes), TAPSIM_ERR_NULL);

    /* An MC simulation passed as a DMD one is refused by its magic. */
    mc_config.particles = 20;
    mc_config.box_x = mc_config.box_z = 4.0;
    TRY(tapsim_mc_create(&mc_config, &mc));
    foreign = (tapsim_dmd *)(void *)mc;
    EXPECT(tapsim_dmd_state_hash(foreign, &h), TAPSIM_ERR_BAD_HANDLE);
    EXPECT(tapsim_dmd_pour(foreign, &p), TAPSIM_ERR_BAD_HANDLE);
    EXPECT(tapsim_dmd_begin_path(foreign, 4, &p), TAPSIM_ERR_BAD_HANDLE);
    EXPECT(tapsim_dmd_begin_tap_with(foreign, 1e-3, 0.05, 0.1, &p), TAPSIM_ERR_BAD_HANDLE);
    EXPECT(tapsim_dmd_destroy(foreign), TAPSIM_ERR_BAD_HANDLE);
    TRY(tapsim_mc_destroy(mc));
}

static void empty_idle_busy(void)
{
    tapsim_dmd_config c = small_config();
    tapsim_dmd *sim = NULL;
    tapsim_dmd_progress p;
    tapsim_dmd_measures m;
    size_t n;
    double out[LEN];
    uint64_t before;

    TRY(tapsim_dmd_create(&c, &sim));
    before = hash_of(sim);
    EXPECT(tapsim_dmd_measure(sim, &m), TAPSIM_ERR_EMPTY);
    EXPECT(tapsim_dmd_begin_tap(sim, &p), TAPSIM_ERR_EMPTY);
    EXPECT(tapsim_dmd_begin_run(sim, 10, &p), TAPSIM_ERR_EMPTY);
    EXPECT(tapsim_dmd_profile_len(sim, 0.1, &n), TAPSIM_ERR_EMPTY);
    EXPECT(tapsim_dmd_advance(sim, 10, &p), TAPSIM_ERR_IDLE);
    UNCHANGED(sim, before);

    TRY(tapsim_dmd_begin_pour(sim, &p));
    TRY(tapsim_dmd_advance(sim, 100, &p));
    before = hash_of(sim);
    EXPECT(tapsim_dmd_advance(sim, 0, &p), TAPSIM_ERR_INVALID_ARGUMENT);
    EXPECT(tapsim_dmd_begin_pour(sim, &p), TAPSIM_ERR_BUSY);
    EXPECT(tapsim_dmd_begin_tap(sim, &p), TAPSIM_ERR_BUSY);
    TRY(tapsim_dmd_get_vectors(sim, TAPSIM_DMD_POSITIONS, out, LEN, &n));
    EXPECT(tapsim_dmd_set_state(sim, out, out, out, LEN), TAPSIM_ERR_BUSY);
    UNCHANGED(sim, before);
    TRY(tapsim_dmd_cancel(sim));
    TRY(tapsim_dmd_measure(sim, &m));
    CHECK(m.outcome == TAPSIM_OUTCOME_CAPPED && m.operation == TAPSIM_OPERATION_POUR);
    EXPECT(tapsim_dmd_advance(sim, 10, &p), TAPSIM_ERR_IDLE);
    EXPECT(tapsim_dmd_begin_run(sim, 0, &p), TAPSIM_ERR_INVALID_ARGUMENT);
    TRY(tapsim_dmd_destroy(sim));
}

static void refusals(tapsim_dmd *sim)
{
    tapsim_dmd_limits limits;
    uint64_t before = hash_of(sim);
    double pos[LEN], vel[LEN], ang[LEN], bad[LEN], small[4];
    double profile[4096];
    size_t n = 7, bins = 0;

    TRY(tapsim_dmd_get_vectors(sim, TAPSIM_DMD_POSITIONS, pos, LEN, &n));
    TRY(tapsim_dmd_get_vectors(sim, TAPSIM_DMD_VELOCITIES, vel, LEN, &n));
    TRY(tapsim_dmd_get_vectors(sim, TAPSIM_DMD_ANGULAR_VELOCITIES, ang, LEN, &n));
    CHECK(n == LEN);
    n = 7;
    EXPECT(tapsim_dmd_get_vectors(sim, 4, pos, LEN, &n), TAPSIM_ERR_UNKNOWN_ENUM);
    EXPECT(tapsim_dmd_get_vectors(sim, TAPSIM_DMD_FORCES, small, 4, &n),
           TAPSIM_ERR_BUFFER_TOO_SMALL);
    EXPECT(tapsim_dmd_get_vectors(sim, TAPSIM_DMD_FORCES, NULL, LEN, &n), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_get_vectors(sim, TAPSIM_DMD_FORCES, pos, LEN, NULL), TAPSIM_ERR_NULL);
    CHECK(n == 7);

    EXPECT(tapsim_dmd_set_state(sim, pos, vel, ang, LEN - 3), TAPSIM_ERR_WRONG_LENGTH);
    EXPECT(tapsim_dmd_set_state(sim, pos, vel, ang, LEN - 1), TAPSIM_ERR_WRONG_LENGTH);
    EXPECT(tapsim_dmd_set_state(sim, pos, NULL, ang, LEN), TAPSIM_ERR_NULL);
    memcpy(bad, pos, sizeof bad);
    bad[4] = NAN;
    EXPECT(tapsim_dmd_set_state(sim, bad, vel, ang, LEN), TAPSIM_ERR_NOT_FINITE);
    memcpy(bad, vel, sizeof bad);
    bad[0] = INFINITY;
    EXPECT(tapsim_dmd_set_state(sim, pos, bad, ang, LEN), TAPSIM_ERR_NOT_FINITE);
    EXPECT(tapsim_dmd_set_velocities(sim, bad, ang, LEN), TAPSIM_ERR_NOT_FINITE);
    EXPECT(tapsim_dmd_set_velocities(sim, vel, ang, LEN - 3), TAPSIM_ERR_WRONG_LENGTH);
    memcpy(bad, pos, sizeof bad);
    bad[3] = -1e-3; /* x of sphere 1 left of the box */
    EXPECT(tapsim_dmd_set_state(sim, bad, vel, ang, LEN), TAPSIM_ERR_OUTSIDE_BOX);
    memcpy(bad, pos, sizeof bad);
    bad[1] = -1.0; /* below the floor */
    EXPECT(tapsim_dmd_set_state(sim, bad, vel, ang, LEN), TAPSIM_ERR_OUTSIDE_BOX);
    /* Finite but outside tapsim_dmd_limits: refused alike by both calls. */
    TRY(tapsim_dmd_get_limits(sim, &limits));
    CHECK(limits.speed > 100.0 && limits.spin > limits.speed && limits.height > 1e3);
    EXPECT(tapsim_dmd_get_limits(sim, NULL), TAPSIM_ERR_NULL);
    memcpy(bad, vel, sizeof bad);
    bad[1] = 1e300;
    EXPECT(tapsim_dmd_set_velocities(sim, bad, ang, LEN), TAPSIM_ERR_OUT_OF_RANGE);
    EXPECT(tapsim_dmd_set_state(sim, pos, bad, ang, LEN), TAPSIM_ERR_OUT_OF_RANGE);
    bad[1] = -2.0 * limits.speed;
    EXPECT(tapsim_dmd_set_velocities(sim, bad, ang, LEN), TAPSIM_ERR_OUT_OF_RANGE);
    bad[1] = 2.0 * limits.spin;
    EXPECT(tapsim_dmd_set_velocities(sim, vel, bad, LEN), TAPSIM_ERR_OUT_OF_RANGE);
    memcpy(bad, pos, sizeof bad);
    bad[1] = 2.0 * limits.height;
    EXPECT(tapsim_dmd_set_state(sim, bad, vel, ang, LEN), TAPSIM_ERR_OUT_OF_RANGE);
    UNCHANGED(sim, before);

    EXPECT(tapsim_dmd_profile_len(sim, 0.0, &bins), TAPSIM_ERR_INVALID_ARGUMENT);
    EXPECT(tapsim_dmd_profile_len(sim, NAN, &bins), TAPSIM_ERR_INVALID_ARGUMENT);
    TRY(tapsim_dmd_profile_len(sim, 0.1, &bins));
    n = 7;
    EXPECT(tapsim_dmd_profile(sim, 0.1, profile, bins - 1, &n), TAPSIM_ERR_BUFFER_TOO_SMALL);
    CHECK(n == 7);
    EXPECT(tapsim_dmd_measure(sim, NULL), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_time_step(sim, NULL), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_get_config(sim, NULL), TAPSIM_ERR_NULL);
    UNCHANGED(sim, before);
}

static void snapshots(tapsim_dmd *sim)
{
    tapsim_dmd_config c = small_config(), other = small_config();
    tapsim_dmd *target = NULL, *different = NULL;
    tapsim_mc_config mc_config = tapsim_mc_config_default();
    tapsim_mc *mc = NULL;
    unsigned char *snap, *copy, mc_snap[4096];
    size_t max = 0, size = 0, written = 0, mc_len = 0, k;
    uint64_t before;

    TRY(tapsim_dmd_snapshot_max_size(&c, &max));
    TRY(tapsim_dmd_snapshot_size(sim, &size));
    CHECK(size <= max);
    snap = malloc(max);
    copy = malloc(max);
    if (snap == NULL || copy == NULL) {
        exit(1);
    }
    EXPECT(tapsim_dmd_snapshot_write(sim, snap, size - 1, &written), TAPSIM_ERR_BUFFER_TOO_SMALL);
    EXPECT(tapsim_dmd_snapshot_write(sim, NULL, size, &written), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_snapshot_write(sim, snap, size, NULL), TAPSIM_ERR_NULL);
    CHECK(written == 0);
    TRY(tapsim_dmd_snapshot_write(sim, snap, size, &written));
    CHECK(written == size);

    /* The target: another bed, some steps into a tap. */
    TRY(tapsim_dmd_create(&c, &target));
    TRY(tapsim_dmd_pour(target, NULL));
    TRY(tapsim_dmd_begin_tap(target, NULL));
    TRY(tapsim_dmd_advance(target, 50, NULL));
    before = hash_of(target);
    EXPECT(tapsim_dmd_snapshot_read(target, NULL, size), TAPSIM_ERR_NULL);
    for (k = 0; k < size; k += 37) {
        EXPECT(tapsim_dmd_snapshot_read(target, snap, k), TAPSIM_ERR_SNAPSHOT_TRUNCATED);
    }
    for (k = 0; k < size; k += 5) {
        memcpy(copy, snap, size);
        copy[k] ^= 0x10;
        CHECK(tapsim_dmd_snapshot_read(target, copy, size) != TAPSIM_OK);
    }
    memcpy(copy, snap, size);
    copy[8] = 9; /* format version */
    EXPECT(tapsim_dmd_snapshot_read(target, copy, size), TAPSIM_ERR_SNAPSHOT_VERSION);
    UNCHANGED(target, before);

    /* An MC snapshot, and a DMD snapshot of another configuration. */
    mc_config.particles = 20;
    mc_config.box_x = mc_config.box_z = 4.0;
    TRY(tapsim_mc_create(&mc_config, &mc));
    TRY(tapsim_mc_pour(mc, NULL));
    TRY(tapsim_mc_snapshot_write(mc, mc_snap, sizeof mc_snap, &mc_len));
    EXPECT(tapsim_dmd_snapshot_read(target, mc_snap, mc_len), TAPSIM_ERR_SNAPSHOT_INCOMPATIBLE);
    EXPECT(tapsim_mc_snapshot_read(mc, snap, size), TAPSIM_ERR_SNAPSHOT_INCOMPATIBLE);
    TRY(tapsim_mc_destroy(mc));
    other.friction = 0.3;
    TRY(tapsim_dmd_create(&other, &different));
    EXPECT(tapsim_dmd_snapshot_read(different, snap, size), TAPSIM_ERR_SNAPSHOT_INCOMPATIBLE);
    TRY(tapsim_dmd_destroy(different));
    UNCHANGED(target, before);

    /* The intact snapshot is accepted and gives the source's hash. */
    TRY(tapsim_dmd_snapshot_read(target, snap, size));
    CHECK(hash_of(target) == hash_of(sim));
    TRY(tapsim_dmd_destroy(target));
    free(snap);
    free(copy);
}

/* What a path callback does, for the refusal checks. */
enum floor_mode {
    FLOOR_REST,
    FLOOR_NAN_Y,
    FLOOR_INF_YDOT,
    FLOOR_UNWRITTEN,
    FLOOR_REFUSE,
    FLOOR_FAR,     /* a finite floor far outside tapsim_dmd_limits */
    FLOOR_REENTER  /* calls back into its own simulation, then rests */
};

typedef struct {
    enum floor_mode mode;
    uint64_t refuse_at; /* FLOOR_REFUSE: the path step refused (earlier steps at rest) */
    uint64_t calls;
    tapsim_dmd *sim;    /* FLOOR_REENTER: the simulation calling */
    unsigned reentries; /* FLOOR_REENTER: calls refused with TAPSIM_ERR_REENTRANT */
} floor_user;

static int32_t floor_callback(void *user, uint64_t step, double *y, double *ydot)
{
    floor_user *u = (floor_user *)user;
    u->calls++;
    switch (u->mode) {
    case FLOOR_NAN_Y: *y = NAN, *ydot = 0.0; return 0;
    case FLOOR_INF_YDOT: *y = 0.0, *ydot = INFINITY; return 0;
    case FLOOR_UNWRITTEN: return 0;
    case FLOOR_FAR: *y = 1e200, *ydot = 0.0; return 0;
    case FLOOR_REENTER: {
        uint64_t h = 0;
        u->reentries += tapsim_dmd_state_hash(u->sim, &h) == TAPSIM_ERR_REENTRANT;
        u->reentries += tapsim_dmd_cancel(u->sim) == TAPSIM_ERR_REENTRANT;
        u->reentries += tapsim_dmd_destroy(u->sim) == TAPSIM_ERR_REENTRANT;
        u->reentries +=
            tapsim_dmd_advance_path_callback(u->sim, 1, floor_callback, user, NULL) ==
            TAPSIM_ERR_REENTRANT;
        *y = 0.0, *ydot = 0.0;
        return 0;
    }
    case FLOOR_REFUSE:
        if (step >= u->refuse_at) {
            return -3;
        }
        *y = 0.0, *ydot = 0.0;
        return 0;
    default: *y = 0.0, *ydot = 0.0; return 0;
    }
}

static uint64_t steps_of(tapsim_dmd *sim)
{
    tapsim_dmd_measures m;
    TRY(tapsim_dmd_measure(sim, &m));
    return m.steps;
}

/* The new calls with a NULL or foreign handle, and on an empty simulation. */
static void path_handles(void)
{
    tapsim_dmd_config c = small_config();
    tapsim_dmd *sim = NULL;
    tapsim_dmd_progress p;
    floor_user user = {FLOOR_REST, 0, 0, NULL, 0};
    double table[8] = {0.0}, y = 7.0, ydot = 7.0;
    uint64_t before;

    EXPECT(tapsim_dmd_begin_tap_with(NULL, 1e-3, 0.05, 0.1, &p), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_begin_tap_gamma(NULL, 1.0, 0.05, 0.1, &p), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_tap_floor(NULL, 1e-3, 0.05, 0.1, 1, &y, &ydot), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_begin_path(NULL, 4, &p), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_advance_path_table(NULL, 4, table, 4, &p), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_advance_path_callback(NULL, 4, floor_callback, &user, &p), TAPSIM_ERR_NULL);
    CHECK(user.calls == 0 && y == 7.0 && ydot == 7.0);

    TRY(tapsim_dmd_create(&c, &sim));
    before = hash_of(sim);
    EXPECT(tapsim_dmd_begin_path(sim, 4, &p), TAPSIM_ERR_EMPTY);
    EXPECT(tapsim_dmd_begin_tap_with(sim, 1e-3, 0.05, 0.1, &p), TAPSIM_ERR_EMPTY);
    EXPECT(tapsim_dmd_begin_tap_gamma(sim, 1.0, 0.05, 0.1, &p), TAPSIM_ERR_EMPTY);
    EXPECT(tapsim_dmd_advance_path_table(sim, 4, table, 4, &p), TAPSIM_ERR_IDLE);
    EXPECT(tapsim_dmd_advance_path_callback(sim, 4, floor_callback, &user, &p), TAPSIM_ERR_IDLE);
    /* The built-in tap's floor needs no bed, only the time step. */
    EXPECT(tapsim_dmd_tap_floor(sim, 1e-3, 0.05, 0.1, 1, &y, &ydot), TAPSIM_OK);
    CHECK(y > 0.0 && ydot > 0.0);
    CHECK(user.calls == 0);
    UNCHANGED(sim, before);
    TRY(tapsim_dmd_destroy(sim));
    CHECK(strcmp(tapsim_status_str(TAPSIM_ERR_CALLBACK), tapsim_status_str(999)) != 0);
}

/* Explicit taps: every bad parameter refused, nothing changed; good ones equal the configured. */
static void taps_with(tapsim_dmd *sim)
{
    tapsim_dmd_config c = small_config();
    tapsim_dmd_progress p;
    struct {
        double a, tau, rest;
    } bad[] = {{NAN, 0.05, 0.1},  {-1e-3, 0.05, 0.1},    {INFINITY, 0.05, 0.1},
               {2e3, 0.05, 0.1},  {1e-3, 0.0, 0.1},      {1e-3, -0.05, 0.1},
               {1e-3, NAN, 0.1},  {1e-3, INFINITY, 0.1}, {1e-3, 2e6, 0.1},
               {1e-3, 0.05, -0.1}, {1e-3, 0.05, NAN},    {1e-3, 0.05, INFINITY},
               {1e-3, 0.05, 2e6}, {1e-3, 1e-9, 0.0}};
    double gammas[] = {NAN, -1.0, INFINITY, -INFINITY};
    double y = 7.0, ydot = 7.0, dt = 0.0;
    uint64_t before = hash_of(sim), steps;
    size_t k;

    p.used = 12345;
    for (k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        EXPECT(tapsim_dmd_begin_tap_with(sim, bad[k].a, bad[k].tau, bad[k].rest, &p),
               TAPSIM_ERR_INVALID_ARGUMENT);
        EXPECT(tapsim_dmd_tap_floor(sim, bad[k].a, bad[k].tau, bad[k].rest, 1, &y, &ydot),
               TAPSIM_ERR_INVALID_ARGUMENT);
        /* Γ carries the amplitude: the same duration and rest checks. */
        if (isfinite(bad[k].a) && bad[k].a >= 0.0 && bad[k].a <= 1e3) {
            EXPECT(tapsim_dmd_begin_tap_gamma(sim, 1.0, bad[k].tau, bad[k].rest, &p),
                   TAPSIM_ERR_INVALID_ARGUMENT);
        }
    }
    for (k = 0; k < sizeof gammas / sizeof gammas[0]; k++) {
        EXPECT(tapsim_dmd_begin_tap_gamma(sim, gammas[k], 0.05, 0.1, &p),
               TAPSIM_ERR_INVALID_ARGUMENT);
    }
    /* Γ so large that the amplitude passes its limit. */
    EXPECT(tapsim_dmd_begin_tap_gamma(sim, 1e9, 1.0, 0.1, &p), TAPSIM_ERR_INVALID_ARGUMENT);
    CHECK(p.used == 12345 && y == 7.0 && ydot == 7.0);
    UNCHANGED(sim, before);

    /* The step of tap_floor: 1 ..= the tap's steps; the last one at rest. */
    TRY(tapsim_dmd_time_step(sim, &dt));
    steps = (uint64_t)floor((c.tap_duration + c.tap_rest) / dt + 0.5);
    EXPECT(tapsim_dmd_tap_floor(sim, c.tap_amplitude, c.tap_duration, c.tap_rest, 0, &y, &ydot),
           TAPSIM_ERR_INVALID_ARGUMENT);
    EXPECT(tapsim_dmd_tap_floor(sim, c.tap_amplitude, c.tap_duration, c.tap_rest, steps + 1, &y,
                                &ydot),
           TAPSIM_ERR_INVALID_ARGUMENT);
    EXPECT(tapsim_dmd_tap_floor(sim, c.tap_amplitude, c.tap_duration, c.tap_rest, 1, NULL, &ydot),
           TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_tap_floor(sim, c.tap_amplitude, c.tap_duration, c.tap_rest, 1, &y, NULL),
           TAPSIM_ERR_NULL);
    CHECK(y == 7.0 && ydot == 7.0);
    EXPECT(tapsim_dmd_tap_floor(sim, c.tap_amplitude, c.tap_duration, c.tap_rest, steps, &y,
                                &ydot),
           TAPSIM_OK);
    CHECK(y == 0.0 && ydot == 0.0);
    EXPECT(tapsim_dmd_tap_floor(sim, c.tap_amplitude, c.tap_duration, c.tap_rest, steps - 1, &y,
                                &ydot),
           TAPSIM_OK);
    CHECK(y == 0.0 && ydot == 0.0); /* in the rest */
    UNCHANGED(sim, before);

    /* While a tap runs: no other tap, no path, and a path call is refused. */
    {
        tapsim_dmd *twin = NULL;
        double table[4] = {0.0};
        floor_user user = {FLOOR_REST, 0, 0, NULL, 0};
        unsigned char *snap;
        size_t size = 0, written = 0;
        TRY(tapsim_dmd_snapshot_size(sim, &size));
        snap = malloc(size);
        if (snap == NULL) {
            exit(1);
        }
        TRY(tapsim_dmd_snapshot_write(sim, snap, size, &written));
        TRY(tapsim_dmd_create(&c, &twin));
        TRY(tapsim_dmd_snapshot_read(twin, snap, size));
        TRY(tapsim_dmd_begin_tap_gamma(twin, 1.0, 0.05, 0.01, &p));
        CHECK(p.operation == TAPSIM_OPERATION_TAP && p.steps == 0 && p.done == 0);
        TRY(tapsim_dmd_advance(twin, 10, &p));
        before = hash_of(twin);
        EXPECT(tapsim_dmd_begin_tap_with(twin, 1e-3, 0.05, 0.1, &p), TAPSIM_ERR_BUSY);
        EXPECT(tapsim_dmd_begin_tap_gamma(twin, 1.0, 0.05, 0.1, &p), TAPSIM_ERR_BUSY);
        EXPECT(tapsim_dmd_begin_path(twin, 10, &p), TAPSIM_ERR_BUSY);
        EXPECT(tapsim_dmd_advance_path_table(twin, 1, table, 2, &p), TAPSIM_ERR_INVALID_ARGUMENT);
        EXPECT(tapsim_dmd_advance_path_callback(twin, 1, floor_callback, &user, &p),
               TAPSIM_ERR_INVALID_ARGUMENT);
        CHECK(user.calls == 0);
        UNCHANGED(twin, before);
        /* The floor is off its rest mid-lift: once the tap is cancelled, it stays where it is,
         * and no new tap starts until it is back at 0. */
        TRY(tapsim_dmd_cancel(twin));
        before = hash_of(twin);
        EXPECT(tapsim_dmd_begin_tap_with(twin, 1e-3, 0.05, 0.1, &p), TAPSIM_ERR_INVALID_ARGUMENT);
        UNCHANGED(twin, before);
        TRY(tapsim_dmd_destroy(twin));

        /* Gravity 0: Γ has no meaning. */
        c.gravity = 0.0;
        TRY(tapsim_dmd_create(&c, &twin));
        TRY(tapsim_dmd_pour(twin, NULL));
        before = hash_of(twin);
        EXPECT(tapsim_dmd_begin_tap_gamma(twin, 1.0, 0.05, 0.1, &p), TAPSIM_ERR_INVALID_ARGUMENT);
        TRY(tapsim_dmd_begin_tap_with(twin, 1e-3, 0.05, 0.0, &p));
        TRY(tapsim_dmd_cancel(twin));
        TRY(tapsim_dmd_destroy(twin));
        free(snap);
    }
}

/* A host path: every refusal of the table and callback calls leaves the simulation unchanged. */
static void paths(tapsim_dmd *sim)
{
    enum { STEPS = 40 };
    tapsim_dmd_config c = small_config();
    tapsim_dmd *twin = NULL;
    tapsim_dmd_progress p;
    floor_user user = {FLOOR_REST, 0, 0, NULL, 0};
    double table[2 * STEPS + 2], bad[2 * STEPS], y = 0.0, ydot = 0.0;
    unsigned char *snap;
    size_t size = 0, written = 0, k;
    uint64_t before, at;

    memset(table, 0, sizeof table);
    before = hash_of(sim);
    EXPECT(tapsim_dmd_advance_path_table(sim, 4, table, STEPS, &p), TAPSIM_ERR_IDLE);
    EXPECT(tapsim_dmd_advance_path_callback(sim, 4, floor_callback, &user, &p), TAPSIM_ERR_IDLE);
    EXPECT(tapsim_dmd_begin_path(sim, 0, &p), TAPSIM_ERR_INVALID_ARGUMENT);
    UNCHANGED(sim, before);

    TRY(tapsim_dmd_begin_path(sim, STEPS, &p));
    CHECK(p.operation == TAPSIM_OPERATION_PATH && p.steps == 0 && p.done == 0);
    TRY(tapsim_dmd_advance_path_table(sim, 5, table, STEPS, &p));
    CHECK(p.used == 5 && p.steps == 5);
    before = hash_of(sim);
    at = steps_of(sim);
    p.used = 12345;
    EXPECT(tapsim_dmd_begin_path(sim, STEPS, &p), TAPSIM_ERR_BUSY);
    EXPECT(tapsim_dmd_begin_tap(sim, &p), TAPSIM_ERR_BUSY);
    EXPECT(tapsim_dmd_begin_tap_with(sim, 1e-3, 0.05, 0.1, &p), TAPSIM_ERR_BUSY);
    EXPECT(tapsim_dmd_begin_run(sim, 5, &p), TAPSIM_ERR_BUSY);
    EXPECT(tapsim_dmd_advance(sim, 5, &p), TAPSIM_ERR_INVALID_ARGUMENT);

    /* Table: budget, pointers, length, values. */
    EXPECT(tapsim_dmd_advance_path_table(sim, 0, table, STEPS, &p), TAPSIM_ERR_INVALID_ARGUMENT);
    EXPECT(tapsim_dmd_advance_path_table(sim, 5, NULL, STEPS, &p), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_advance_path_table(sim, 5, NULL, 0, &p), TAPSIM_ERR_NULL);
    EXPECT(tapsim_dmd_advance_path_table(sim, 5, (const double *)(const void *)((char *)table + 1),
                                         STEPS, &p),
           TAPSIM_ERR_MISALIGNED);
    EXPECT(tapsim_dmd_advance_path_table(sim, 5, table, SIZE_MAX, &p),
           TAPSIM_ERR_INVALID_ARGUMENT);
    EXPECT(tapsim_dmd_advance_path_table(sim, 5, table, (SIZE_MAX / 2) / sizeof(double), &p),
           TAPSIM_ERR_INVALID_ARGUMENT);
    /* Rows 0 .. 4 are used already; this call would read rows 5 .. 14. */
    EXPECT(tapsim_dmd_advance_path_table(sim, 10, table, 0, &p), TAPSIM_ERR_WRONG_LENGTH);
    EXPECT(tapsim_dmd_advance_path_table(sim, 10, table, 5, &p), TAPSIM_ERR_WRONG_LENGTH);
    EXPECT(tapsim_dmd_advance_path_table(sim, 10, table, 14, &p), TAPSIM_ERR_WRONG_LENGTH);
    /* A budget past the path's end reads only to the end: all its rows are needed. */
    EXPECT(tapsim_dmd_advance_path_table(sim, 1000, table, STEPS - 1, &p),
           TAPSIM_ERR_WRONG_LENGTH);
    for (k = 10; k < 2 * 15; k += 3) {
        memcpy(bad, table, sizeof bad);
        bad[k] = (k % 2 == 0) ? NAN : INFINITY; /* y or ydot of a row this call reads */
        EXPECT(tapsim_dmd_advance_path_table(sim, 10, bad, STEPS, &p), TAPSIM_ERR_NOT_FINITE);
    }
    memcpy(bad, table, sizeof bad);
    bad[2 * 14 + 1] = -INFINITY;
    EXPECT(tapsim_dmd_advance_path_table(sim, 10, bad, STEPS, &p), TAPSIM_ERR_NOT_FINITE);
    memcpy(bad, table, sizeof bad);
    bad[2 * 12] = 1e200; /* finite, far outside tapsim_dmd_limits */
    EXPECT(tapsim_dmd_advance_path_table(sim, 10, bad, STEPS, &p), TAPSIM_ERR_OUT_OF_RANGE);

    /* Callback: NULL, refusals, non-finite or unwritten outputs. */
    EXPECT(tapsim_dmd_advance_path_callback(sim, 0, floor_callback, &user, &p),
           TAPSIM_ERR_INVALID_ARGUMENT);
    EXPECT(tapsim_dmd_advance_path_callback(sim, 5, NULL, &user, &p), TAPSIM_ERR_NULL);
    CHECK(user.calls == 0);
    user.mode = FLOOR_REFUSE;
    user.refuse_at = 6; /* the path's next step: 5 are done */
    EXPECT(tapsim_dmd_advance_path_callback(sim, 5, floor_callback, &user, &p),
           TAPSIM_ERR_CALLBACK);
    CHECK(user.calls == 1);
    user.mode = FLOOR_NAN_Y;
    EXPECT(tapsim_dmd_advance_path_callback(sim, 5, floor_callback, &user, &p),
           TAPSIM_ERR_NOT_FINITE);
    user.mode = FLOOR_INF_YDOT;
    EXPECT(tapsim_dmd_advance_path_callback(sim, 5, floor_callback, &user, &p),
           TAPSIM_ERR_NOT_FINITE);
    user.mode = FLOOR_UNWRITTEN;
    EXPECT(tapsim_dmd_advance_path_callback(sim, 5, floor_callback, &user, &p),
           TAPSIM_ERR_NOT_FINITE);
    user.mode = FLOOR_FAR;
    EXPECT(tapsim_dmd_advance_path_callback(sim, 5, floor_callback, &user, &p),
           TAPSIM_ERR_OUT_OF_RANGE);
    CHECK(user.calls == 5);
    CHECK(p.used == 12345);
    CHECK(steps_of(sim) == at);
    UNCHANGED(sim, before);

    /* Rows past the ones a call reads are not read: a NaN there is fine. */
    memcpy(bad, table, sizeof bad);
    bad[2 * 20] = NAN;
    TRY(tapsim_dmd_snapshot_size(sim, &size));
    snap = malloc(size);
    if (snap == NULL) {
        exit(1);
    }
    TRY(tapsim_dmd_snapshot_write(sim, snap, size, &written));
    TRY(tapsim_dmd_advance_path_table(sim, 10, bad, 15, &p));
    CHECK(p.used == 10 && p.steps == 15);

    /* A callback refusing mid-call: the steps before stay taken, as a twin that took exactly
     * those steps (restored from the snapshot, 5 steps in). */
    user.mode = FLOOR_REFUSE;
    user.refuse_at = 19;
    user.calls = 0;
    p.used = 12345;
    EXPECT(tapsim_dmd_advance_path_callback(sim, 10, floor_callback, &user, &p),
           TAPSIM_ERR_CALLBACK);
    CHECK(user.calls == 4 && p.used == 12345);
    CHECK(steps_of(sim) == at + 13);
    TRY(tapsim_dmd_create(&c, &twin));
    TRY(tapsim_dmd_snapshot_read(twin, snap, size));
    TRY(tapsim_dmd_advance_path_table(twin, 13, table, 18, &p));
    CHECK(p.steps == 18);
    CHECK(hash_of(twin) == hash_of(sim));

    /* The restored twin knows its path's length: the table must reach step STEPS. */
    before = hash_of(twin);
    EXPECT(tapsim_dmd_advance_path_table(twin, 1000, table, STEPS - 1, &p),
           TAPSIM_ERR_WRONG_LENGTH);
    UNCHANGED(twin, before);
    TRY(tapsim_dmd_advance_path_table(twin, 1000, table, STEPS, &p));
    CHECK(p.done == 1 && p.steps == STEPS && p.used == STEPS - 18 &&
          p.outcome == TAPSIM_OUTCOME_DONE && p.operation == TAPSIM_OPERATION_PATH);
    before = hash_of(twin);
    EXPECT(tapsim_dmd_advance_path_table(twin, 1, table, STEPS, &p), TAPSIM_ERR_IDLE);
    UNCHANGED(twin, before);
    TRY(tapsim_dmd_destroy(twin));

    /* Two steps through a callback that calls back into its own simulation: each of its four
     * calls is refused (destroy too: the running call's memory stays), the steps are taken. */
    user.mode = FLOOR_REENTER;
    user.sim = sim;
    user.calls = 0;
    TRY(tapsim_dmd_advance_path_callback(sim, 2, floor_callback, &user, &p));
    CHECK(user.calls == 2 && user.reentries == 8 && p.used == 2);

    /* The rest of the path through the callback, in one call that asks for each step once. */
    user.mode = FLOOR_REST;
    user.calls = 0;
    TRY(tapsim_dmd_advance_path_callback(sim, 1000, floor_callback, &user, &p));
    CHECK(p.done == 1 && p.steps == STEPS && user.calls == STEPS - 20);
    TRY(tapsim_dmd_tap_floor(sim, c.tap_amplitude, c.tap_duration, c.tap_rest, 1, &y, &ydot));
    CHECK(y > 0.0);
    free(snap);
}

int main(void)
{
    tapsim_dmd_config c = small_config();
    tapsim_dmd *sim = NULL;

    check_version();
    configs();
    creation();
    null_and_foreign_handles();
    empty_idle_busy();
    TRY(tapsim_dmd_create(&c, &sim));
    TRY(tapsim_dmd_pour(sim, NULL));
    refusals(sim);
    snapshots(sim);
    path_handles();
    taps_with(sim);
    paths(sim);
    TRY(tapsim_dmd_destroy(sim));
    printf("dmd_bad_input checks %u failures %u\n", checks, failures);
    return failures == 0 ? 0 : 1;
}
