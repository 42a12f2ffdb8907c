/* Drives a pour and a tap in small tapsim_mc_advance slices, as a host's main loop would (one
 * slice per frame, say), and checks the result is bit for bit the blocking calls' result.
 *
 *   stepping [N [BUDGET]]      defaults: N = 300 spheres, 1000 work units per slice
 *
 * Output:
 *   pour slices S trials K v V
 *   tap slices S trials K v V
 *   identical positions 1 measures 1 progress 1
 */
#include <string.h>

#include "example.h"

/* Field-by-field equality (structs may have padding, so no memcmp). */
static int same_measures(const tapsim_mc_measures *a, const tapsim_mc_measures *b)
{
    return memcmp(&a->surface_height, &b->surface_height, sizeof a->surface_height) == 0 &&
           memcmp(&a->bulk_fraction, &b->bulk_fraction, sizeof a->bulk_fraction) == 0 &&
           memcmp(&a->global_fraction, &b->global_fraction, sizeof a->global_fraction) == 0 &&
           memcmp(&a->coordination, &b->coordination, sizeof a->coordination) == 0 &&
           memcmp(&a->mean_height, &b->mean_height, sizeof a->mean_height) == 0 &&
           memcmp(&a->potential_energy, &b->potential_energy, sizeof a->potential_energy) == 0 &&
           memcmp(&a->delta, &b->delta, sizeof a->delta) == 0 && a->trials == b->trials &&
           a->accepted == b->accepted && a->taps == b->taps && a->samples == b->samples &&
           a->settle_trials == b->settle_trials && a->slab_particles == b->slab_particles &&
           a->floor_contacts == b->floor_contacts && a->outcome == b->outcome &&
           a->operation == b->operation;
}

/* Advances the operation in progress to its end in slices of `budget`; returns the slices. */
static unsigned long run_in_slices(tapsim_mc *sim, uint64_t budget, tapsim_mc_progress *last)
{
    unsigned long slices = 0;
    uint64_t used = 0;
    do {
        TRY(tapsim_mc_advance(sim, budget, last));
        if (last->used > budget) {
            fprintf(stderr, "a slice used %llu > budget\n", (unsigned long long)last->used);
            exit(1);
        }
        used += last->used;
        slices++;
    } while (!last->done);
    last->used = used;
    return slices;
}

int main(int argc, char **argv)
{
    unsigned long particles = argc > 1 ? strtoul(argv[1], NULL, 10) : 300;
    uint64_t budget = argc > 2 ? strtoull(argv[2], NULL, 10) : 1000;
    tapsim_mc_config config;
    tapsim_mc *blocking = NULL, *stepped = NULL;
    tapsim_mc_progress pb, ps;
    tapsim_mc_measures mb, ms;
    double *pos_b, *pos_s;
    size_t nb = 0, ns = 0, len;
    unsigned long slices;
    int same_pos, same_m, same_p;

    check_version();
    if (particles < 1 || budget < 1) {
        fprintf(stderr, "usage: stepping [N [BUDGET]]\n");
        return 2;
    }
    len = 3 * (size_t)particles;
    pos_b = malloc(len * sizeof *pos_b);
    pos_s = malloc(len * sizeof *pos_s);
    if (pos_b == NULL || pos_s == NULL) {
        return 1;
    }
    config = tapsim_mc_config_default();
    config.particles = (uint32_t)particles;
    config.box_x = 5.0;
    config.box_z = 5.0;
    config.seed = 7;
    TRY(tapsim_mc_create(&config, &blocking));
    TRY(tapsim_mc_create(&config, &stepped));

    TRY(tapsim_mc_pour(blocking, &pb));
    TRY(tapsim_mc_begin_pour(stepped, &ps));
    slices = run_in_slices(stepped, budget, &ps);
    TRY(tapsim_mc_measure(stepped, &ms));
    printf("pour slices %lu trials %llu v %.4f\n", slices, (unsigned long long)ps.trials,
           ms.bulk_fraction);
    same_p = pb.trials == ps.trials && pb.used == ps.used && pb.outcome == ps.outcome &&
             pb.samples == ps.samples;

    TRY(tapsim_mc_tap(blocking, TAPSIM_TAP_LIFT, 0.25, &pb));
    TRY(tapsim_mc_begin_tap(stepped, TAPSIM_TAP_LIFT, 0.25, &ps));
    slices = run_in_slices(stepped, budget, &ps);
    TRY(tapsim_mc_measure(blocking, &mb));
    TRY(tapsim_mc_measure(stepped, &ms));
    printf("tap slices %lu trials %llu v %.4f\n", slices, (unsigned long long)ps.trials,
           ms.bulk_fraction);
    same_p = same_p && pb.trials == ps.trials && pb.used == ps.used &&
             pb.outcome == ps.outcome && pb.samples == ps.samples &&
             memcmp(&pb.fraction, &ps.fraction, sizeof pb.fraction) == 0 &&
             memcmp(&pb.delta, &ps.delta, sizeof pb.delta) == 0;

    TRY(tapsim_mc_positions(blocking, pos_b, len, &nb));
    TRY(tapsim_mc_positions(stepped, pos_s, len, &ns));
    same_pos = nb == len && ns == len && memcmp(pos_b, pos_s, len * sizeof *pos_b) == 0;
    same_m = same_measures(&mb, &ms);
    printf("identical positions %d measures %d progress %d\n", same_pos, same_m, same_p);

    TRY(tapsim_mc_destroy(blocking));
    TRY(tapsim_mc_destroy(stepped));
    free(pos_b);
    free(pos_s);
    return same_pos && same_m && same_p && slices > 1 ? 0 : 1;
}
