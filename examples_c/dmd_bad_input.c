/* Every tapsim_dmd_* function with bad input: NULL, a stale or foreign config, out-of-range
 * fields, too-small, misaligned or aliased buffers, a foreign (MC) handle, unknown enum values,
 * an empty, idle or busy simulation, bad imported states, and truncated, corrupted, wrong-version,
 * foreign-engine and incompatible snapshots. Each must give its status and leave the simulation's
 * state hash exactly as it was.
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
        EXPECT(tapsim_dmd_state_hash(inside, h), TAPSIM_ERR_ALIASED);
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
    TRY(tapsim_dmd_destroy(sim));
    printf("dmd_bad_input checks %u failures %u\n", checks, failures);
    return failures == 0 ? 0 : 1;
}
