/* Pours a bed and taps it: the paper's protocol. One line per tap with the bulk solids fraction v.
 *
 *   pour_and_tap [N [TAPS [GAMMA]]]
 *
 * Defaults: N = 3456 spheres (the paper's bed), 20 taps of lift gamma = 0.25 d. The box side is
 * 12 d * sqrt(N / 3456), so any N gives a bed as deep as the paper's (about 22 d).
 * Output lines (stable, space separated key value pairs):
 *   tapsim VERSION
 *   config particles N box L taps T gamma G
 *   pour outcome O trials K v V vg VG hs H nc C
 *   tap I outcome O trials K v V vg VG hs H nc C
 *   done taps T v_first V1 v_last V2
 */
#include <math.h>

#include "example.h"

int main(int argc, char **argv)
{
    unsigned long particles = argc > 1 ? strtoul(argv[1], NULL, 10) : 3456;
    long taps = argc > 2 ? strtol(argv[2], NULL, 10) : 20;
    double gamma = argc > 3 ? strtod(argv[3], NULL) : 0.25;
    tapsim_mc_config config;
    tapsim_mc *sim = NULL;
    tapsim_mc_progress progress;
    tapsim_mc_measures m;
    double side, v_first = 0.0;
    long k;

    check_version();
    if (particles < 1 || particles > 10000000 || taps < 0) {
        fprintf(stderr, "usage: pour_and_tap [N [TAPS [GAMMA]]]\n");
        return 2;
    }
    side = 12.0 * sqrt((double)particles / 3456.0);

    config = tapsim_mc_config_default();
    config.particles = (uint32_t)particles;
    config.box_x = side;
    config.box_z = side;
    TRY(tapsim_mc_create(&config, &sim));
    printf("tapsim %s\n", tapsim_version());
    printf("config particles %lu box %.4f taps %ld gamma %.4f\n", particles, side, taps, gamma);

    TRY(tapsim_mc_pour(sim, &progress));
    TRY(tapsim_mc_measure(sim, &m));
    printf("pour outcome %s trials %llu v %.4f vg %.4f hs %.3f nc %.3f\n",
           outcome_name(progress.outcome), (unsigned long long)progress.trials, m.bulk_fraction,
           m.global_fraction, m.surface_height, m.coordination);
    fflush(stdout);

    for (k = 1; k <= taps; k++) {
        TRY(tapsim_mc_tap(sim, TAPSIM_TAP_LIFT, gamma, &progress));
        TRY(tapsim_mc_measure(sim, &m));
        if (k == 1) {
            v_first = m.bulk_fraction;
        }
        printf("tap %ld outcome %s trials %llu v %.4f vg %.4f hs %.3f nc %.3f\n", k,
               outcome_name(progress.outcome), (unsigned long long)progress.trials,
               m.bulk_fraction, m.global_fraction, m.surface_height, m.coordination);
        fflush(stdout);
    }
    printf("done taps %ld v_first %.4f v_last %.4f\n", taps, v_first, m.bulk_fraction);
    TRY(tapsim_mc_destroy(sim));
    return 0;
}
