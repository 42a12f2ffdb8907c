/* A host-given floor path: one half-sine tap on a small soft-sphere (DMD) bed, driven by the host
 * through a table and through a callback, checked against tapsim's built-in tap of the same
 * parameters.
 *
 *   dmd_path [N [SIDE [REST]]]     defaults: 60 spheres, a 4 d x 4 d box, a rest of 0.05 s
 *
 * The tap is the paper's half sine (a = 8.97 mm, tau = 1/15 s) with a rest of REST seconds. From
 * one poured bed (a snapshot read into each simulation) it runs:
 *   builtin          tapsim_dmd_tap, the configured tap
 *   tap_with         tapsim_dmd_begin_tap_with with the same a, tau, t_r, advanced in slices
 *   table_tapsim     a path whose table holds tapsim_dmd_tap_floor's rows (tapsim's own bits)
 *   callback_tapsim  a path whose callback asks tapsim_dmd_tap_floor (of another simulation)
 *   table_c          a path whose table this program computes with its C library's sin and cos
 *   callback_c       a path whose callback computes the same formula
 * A path is not a tap, so its state hash differs from the built-in tap's by design (the hash
 * covers the operation and the tap count): the path runs are compared with the tap through their
 * snapshots, which must be byte-identical except for those two fields and the checksum. The C
 * library's sin and cos may differ from tapsim's in the last bit at some step times
 * (rows_differing: rows of the table unequal to tapsim's). Whether the bed then follows another
 * trajectory depends on the bed (without a dashpot the floor velocity does not enter the forces,
 * and a last-bit change of the floor height can vanish in y - y_f), so the table_c and
 * callback_c runs are compared with each other, and with table_tapsim only when no row differs.
 *
 * Output (one line each, "key value" pairs, stable for scripts):
 *   tapsim VERSION
 *   config N n side s dt seconds tap_steps S
 *   builtin steps S v V hash 0x...
 *   tap_with hash 0x... same_hash 0|1
 *   table_tapsim hash 0x... snapshot_bytes B differing_bytes D differing_elsewhere E
 *   callback_tapsim hash 0x... same_hash_as_table 0|1
 *   table_c hash 0x... v V rows_differing R same_hash_as_tapsim 0|1
 *   callback_c hash 0x... same_hash_as_table 0|1
 *   dmd_path match 0|1
 * The program exits non-zero unless match is 1. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "example.h"

/* Offsets in a DMD snapshot (Dmd::write_snapshot's layout: a 32-byte header, then the payload)
 * of the two fields a path and a tap differ in, and the length of the trailing checksum. */
#define SNAP_TAPS (32 + 80)
#define SNAP_OPERATION (32 + 124)
#define SNAP_CHECKSUM 8

/* The same literal as Rust's core::f64::consts::PI: the nearest double to pi. */
static const double pi = 3.14159265358979323846;

/* The tap this program drives: amplitude (m), duration and rest (s), and the step. */
typedef struct {
    double amplitude, duration, rest, dt;
    uint64_t steps;
} half_sine;

/* The floor at the end of step k of the tap, computed here as the header documents it: the half
 * sine at the step time while it is within tau, at rest after, the last step at rest. */
static void c_floor(const half_sine *tap, uint64_t k, double *y, double *ydot)
{
    double t = (double)k * tap->dt;
    *y = 0.0;
    *ydot = 0.0;
    if (k < tap->steps && t >= 0.0 && t <= tap->duration) {
        double w = pi / tap->duration;
        *y = tap->amplitude * sin(w * t);
        *ydot = tap->amplitude * w * cos(w * t);
    }
}

static int32_t c_callback(void *user, uint64_t step, double *y, double *ydot)
{
    c_floor((const half_sine *)user, step, y, ydot);
    return 0;
}

/* A callback that asks tapsim for the built-in tap's floor through another simulation. */
typedef struct {
    tapsim_dmd *oracle;
    half_sine tap;
} oracle_user;

static int32_t tapsim_callback(void *user, uint64_t step, double *y, double *ydot)
{
    const oracle_user *o = (const oracle_user *)user;
    return tapsim_dmd_tap_floor(o->oracle, o->tap.amplitude, o->tap.duration, o->tap.rest, step,
                                y, ydot) == TAPSIM_OK
               ? 0
               : 1;
}

static uint64_t hash_of(tapsim_dmd *sim)
{
    uint64_t h = 0;
    TRY(tapsim_dmd_state_hash(sim, &h));
    return h;
}

static double v_of(tapsim_dmd *sim)
{
    tapsim_dmd_measures m;
    TRY(tapsim_dmd_measure(sim, &m));
    return m.bulk_fraction;
}

/* A simulation of `config` holding the bed in `snap`. */
static tapsim_dmd *from_snapshot(const tapsim_dmd_config *config, const unsigned char *snap,
                                 size_t len)
{
    tapsim_dmd *sim = NULL;
    TRY(tapsim_dmd_create(config, &sim));
    TRY(tapsim_dmd_snapshot_read(sim, snap, len));
    return sim;
}

/* The snapshot of `sim` in a fresh buffer; its length in `*len`. */
static unsigned char *snapshot_of(tapsim_dmd *sim, size_t *len)
{
    size_t size = 0;
    unsigned char *bytes;
    TRY(tapsim_dmd_snapshot_size(sim, &size));
    bytes = malloc(size);
    if (bytes == NULL) {
        exit(1);
    }
    TRY(tapsim_dmd_snapshot_write(sim, bytes, size, len));
    return bytes;
}

/* Runs a path of `steps` steps on `sim` from `table` in slices of `budget` steps. */
static void run_table(tapsim_dmd *sim, const double *table, uint64_t steps, uint64_t budget)
{
    tapsim_dmd_progress p;
    TRY(tapsim_dmd_begin_path(sim, steps, NULL));
    do {
        TRY(tapsim_dmd_advance_path_table(sim, budget, table, (size_t)steps, &p));
    } while (!p.done);
    if (p.steps != steps || p.outcome != TAPSIM_OUTCOME_DONE) {
        fprintf(stderr, "table path ended at step %llu\n", (unsigned long long)p.steps);
        exit(1);
    }
}

static void run_callback(tapsim_dmd *sim, tapsim_dmd_floor_callback callback, void *user,
                         uint64_t steps, uint64_t budget)
{
    tapsim_dmd_progress p;
    TRY(tapsim_dmd_begin_path(sim, steps, NULL));
    do {
        TRY(tapsim_dmd_advance_path_callback(sim, budget, callback, user, &p));
    } while (!p.done);
    if (p.steps != steps || p.outcome != TAPSIM_OUTCOME_DONE) {
        fprintf(stderr, "callback path ended at step %llu\n", (unsigned long long)p.steps);
        exit(1);
    }
}

int main(int argc, char **argv)
{
    tapsim_dmd_config config = tapsim_dmd_config_default();
    tapsim_dmd *poured = NULL, *builtin, *with, *table_tapsim, *callback_tapsim, *table_c,
               *callback_c;
    tapsim_dmd_progress p;
    half_sine tap;
    oracle_user oracle;
    unsigned char *bed, *snap_tap, *snap_path;
    size_t bed_len = 0, tap_len = 0, path_len = 0, i, differing = 0, elsewhere = 0;
    double *exact, *mine;
    uint64_t k, rows_differing = 0, h_builtin, h_table, h_table_c;
    int same_with, same_callback, same_callback_c, match;
    long n = argc > 1 ? strtol(argv[1], NULL, 10) : 60;
    double side = argc > 2 ? strtod(argv[2], NULL) : 4.0;
    double rest = argc > 3 ? strtod(argv[3], NULL) : 0.05;

    check_version();
    if (n < 1 || n > 100000 || !(rest >= 0.0 && rest <= 1.0)) {
        fprintf(stderr, "usage: dmd_path [N [SIDE [REST]]]\n");
        return 2;
    }
    config.particles = (uint32_t)n;
    config.box_x = config.box_z = side; /* in sphere diameters */
    config.tap_rest = rest;
    TRY(tapsim_dmd_create(&config, &poured));
    tap.amplitude = config.tap_amplitude;
    tap.duration = config.tap_duration;
    tap.rest = config.tap_rest;
    TRY(tapsim_dmd_time_step(poured, &tap.dt));
    TRY(tapsim_dmd_pour(poured, NULL));
    bed = snapshot_of(poured, &bed_len);

    /* The built-in tap, and the same tap given explicitly. */
    builtin = from_snapshot(&config, bed, bed_len);
    TRY(tapsim_dmd_tap(builtin, &p));
    tap.steps = p.steps;
    h_builtin = hash_of(builtin);
    snap_tap = snapshot_of(builtin, &tap_len);
    with = from_snapshot(&config, bed, bed_len);
    TRY(tapsim_dmd_begin_tap_with(with, tap.amplitude, tap.duration, tap.rest, NULL));
    do {
        TRY(tapsim_dmd_advance(with, 1000, &p));
    } while (!p.done);
    same_with = hash_of(with) == h_builtin;
    printf("tapsim %s\n", tapsim_version());
    printf("config N %ld side %.3f dt %.6e tap_steps %llu\n", n, side, tap.dt,
           (unsigned long long)tap.steps);
    printf("builtin steps %llu v %.4f hash 0x%016llx\n", (unsigned long long)tap.steps,
           v_of(builtin), (unsigned long long)h_builtin);
    printf("tap_with hash 0x%016llx same_hash %d\n", (unsigned long long)hash_of(with),
           same_with);

    /* The two tables: tapsim's rows, and this program's own. */
    exact = malloc(2 * (size_t)tap.steps * sizeof *exact);
    mine = malloc(2 * (size_t)tap.steps * sizeof *mine);
    if (exact == NULL || mine == NULL) {
        exit(1);
    }
    for (k = 1; k <= tap.steps; k++) {
        double *e = exact + 2 * (k - 1), *c = mine + 2 * (k - 1);
        TRY(tapsim_dmd_tap_floor(poured, tap.amplitude, tap.duration, tap.rest, k, &e[0], &e[1]));
        c_floor(&tap, k, &c[0], &c[1]);
        rows_differing += memcmp(e, c, 2 * sizeof *e) != 0;
    }

    /* tapsim's rows as a table, in one call: the built-in tap's bed, but not a tap. */
    table_tapsim = from_snapshot(&config, bed, bed_len);
    run_table(table_tapsim, exact, tap.steps, UINT64_MAX);
    h_table = hash_of(table_tapsim);
    snap_path = snapshot_of(table_tapsim, &path_len);
    for (i = 0; i < path_len && i < tap_len; i++) {
        int expected = (i >= SNAP_TAPS && i < SNAP_TAPS + 8) ||
                       (i >= SNAP_OPERATION && i < SNAP_OPERATION + 4) ||
                       i >= path_len - SNAP_CHECKSUM;
        if (snap_path[i] != snap_tap[i]) {
            differing++;
            elsewhere += !expected;
        }
    }
    if (path_len != tap_len) {
        elsewhere++;
    }
    printf("table_tapsim hash 0x%016llx snapshot_bytes %zu differing_bytes %zu "
           "differing_elsewhere %zu\n",
           (unsigned long long)h_table, path_len, differing, elsewhere);

    /* tapsim's rows through a callback, in slices. */
    callback_tapsim = from_snapshot(&config, bed, bed_len);
    oracle.oracle = poured;
    oracle.tap = tap;
    run_callback(callback_tapsim, tapsim_callback, &oracle, tap.steps, 777);
    same_callback = hash_of(callback_tapsim) == h_table;
    printf("callback_tapsim hash 0x%016llx same_hash_as_table %d\n",
           (unsigned long long)hash_of(callback_tapsim), same_callback);

    /* This program's own half sine, as a table and as a callback. */
    table_c = from_snapshot(&config, bed, bed_len);
    run_table(table_c, mine, tap.steps, 1000);
    h_table_c = hash_of(table_c);
    printf("table_c hash 0x%016llx v %.4f rows_differing %llu same_hash_as_tapsim %d\n",
           (unsigned long long)h_table_c, v_of(table_c), (unsigned long long)rows_differing,
           h_table_c == h_table);
    callback_c = from_snapshot(&config, bed, bed_len);
    run_callback(callback_c, c_callback, &tap, tap.steps, 777);
    same_callback_c = hash_of(callback_c) == h_table_c;
    printf("callback_c hash 0x%016llx same_hash_as_table %d\n",
           (unsigned long long)hash_of(callback_c), same_callback_c);

    match = same_with && differing > 0 && elsewhere == 0 && same_callback && same_callback_c &&
            (rows_differing > 0 || h_table_c == h_table);
    printf("dmd_path match %d\n", match);

    TRY(tapsim_dmd_destroy(callback_c));
    TRY(tapsim_dmd_destroy(table_c));
    TRY(tapsim_dmd_destroy(callback_tapsim));
    TRY(tapsim_dmd_destroy(table_tapsim));
    TRY(tapsim_dmd_destroy(with));
    TRY(tapsim_dmd_destroy(builtin));
    TRY(tapsim_dmd_destroy(poured));
    free(exact);
    free(mine);
    free(bed);
    free(snap_tap);
    free(snap_path);
    return match ? 0 : 1;
}
