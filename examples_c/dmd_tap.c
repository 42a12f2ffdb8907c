/* A few of the paper's half-sine floor taps on a small soft-sphere (DMD) bed, printing v per tap.
 *
 *   dmd_tap [N [TAPS [SIDE]]]     defaults: 200 spheres, 3 taps, a 5 d x 5 d box
 *
 * Output (one line each, "key value" pairs, stable for scripts):
 *   tapsim VERSION
 *   config N n side s dt seconds
 *   pour steps S outcome settled v V kinetic K
 *   tap K steps S v V kinetic E contacts C floor_contacts F hash 0x...
 *   done taps K hash 0x...
 * v is the bulk solids fraction, kinetic the kinetic energy per particle in m g d at the end of
 * the tap's rest (not zero: docs/model.md §2), hash the state hash. */
#include <stdio.h>
#include <stdlib.h>

#include "example.h"

static const char *dmd_outcome(uint32_t outcome)
{
    switch (outcome) {
    case TAPSIM_OUTCOME_RUNNING: return "running";
    case TAPSIM_OUTCOME_SETTLED: return "settled";
    case TAPSIM_OUTCOME_CAPPED: return "capped";
    case TAPSIM_OUTCOME_DONE: return "done";
    default: return "unknown";
    }
}

int main(int argc, char **argv)
{
    tapsim_dmd_config config = tapsim_dmd_config_default(); /* the paper's preset */
    tapsim_dmd *sim = NULL;
    tapsim_dmd_progress progress;
    tapsim_dmd_measures m;
    uint64_t hash = 0;
    double dt = 0.0;
    long n = argc > 1 ? strtol(argv[1], NULL, 10) : 200;
    long taps = argc > 2 ? strtol(argv[2], NULL, 10) : 3;
    double side = argc > 3 ? strtod(argv[3], NULL) : 5.0;
    long k;

    check_version();
    if (n < 1 || n > 100000 || taps < 0 || taps > 1000) {
        fprintf(stderr, "usage: dmd_tap [N [TAPS [SIDE]]]\n");
        return 2;
    }
    config.particles = (uint32_t)n;
    config.box_x = config.box_z = side; /* in sphere diameters */
    TRY(tapsim_dmd_create(&config, &sim));
    TRY(tapsim_dmd_time_step(sim, &dt));
    printf("tapsim %s\n", tapsim_version());
    printf("config N %ld side %.3f dt %.6e\n", n, side, dt);

    TRY(tapsim_dmd_pour(sim, &progress));
    TRY(tapsim_dmd_measure(sim, &m));
    printf("pour steps %llu outcome %s v %.4f kinetic %.3e\n",
           (unsigned long long)progress.steps, dmd_outcome(progress.outcome), m.bulk_fraction,
           progress.kinetic);
    for (k = 1; k <= taps; k++) {
        TRY(tapsim_dmd_tap(sim, &progress));
        TRY(tapsim_dmd_measure(sim, &m));
        TRY(tapsim_dmd_state_hash(sim, &hash));
        printf("tap %ld steps %llu v %.4f kinetic %.3e contacts %u floor_contacts %u hash "
               "0x%016llx\n",
               k, (unsigned long long)progress.steps, m.bulk_fraction, progress.kinetic,
               (unsigned)m.pair_contacts, (unsigned)m.floor_contacts, (unsigned long long)hash);
    }
    TRY(tapsim_dmd_state_hash(sim, &hash));
    printf("done taps %ld hash 0x%016llx\n", taps, (unsigned long long)hash);
    TRY(tapsim_dmd_destroy(sim));
    return 0;
}
