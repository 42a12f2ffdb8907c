/* Deterministic replay through the C library: a snapshot written in one process and restored in a
 * fresh one continues exactly as the uninterrupted run, bit for bit (same final state hash).
 *
 *   replay save FILE [N [TAPS [K]]]    pour, taps 1 .. K-1, then stop in the middle of tap K's
 *                                      settle and write a snapshot to FILE
 *   replay resume FILE [N [TAPS [K]]]  in a fresh process: read FILE into a new simulation, finish
 *                                      tap K, run taps K+1 .. TAPS; then run the same pour and
 *                                      TAPS taps uninterrupted and compare the final state hashes
 *   replay golden                      the golden scenario of tests/replay.rs (N = 500 in a
 *                                      6 d x 6 d box, seed 20240611, pour + 5 taps of 0.25 d)
 *
 * Defaults: N = 300 spheres (box side 12 d * sqrt(N / 3456), as pour_and_tap), TAPS = 3, K = 2;
 * lift taps of 0.25 d, seed 7. Run save and resume with the same N, TAPS and K.
 * Output lines (stable, space separated key value pairs; hashes as 0x and 16 hex digits):
 *   save tap K busy B trials T hash H bytes S
 *   restore tap K busy B trials T hash H bytes S
 *   resumed taps T hash H v V trials T
 *   uninterrupted taps T hash H v V trials T
 *   match M                              (1: equal hashes; exit status 0 only then)
 *   golden hash H v V v_bits X trials T snapshot_bytes S snapshot_fnv F
 * Exit status: 0 on success, 1 on a failed call or a mismatch, 2 on bad arguments.
 */
#include <inttypes.h>
#include <math.h>
#include <string.h>

#include "example.h"

#define GAMMA 0.25
#define SEED 7

/* FNV-1a 64 of `len` bytes: the checksum the snapshot format uses, here to pin its bytes. */
static uint64_t fnv1a64(const uint8_t *bytes, size_t len)
{
    uint64_t h = UINT64_C(0xcbf29ce484222325);
    size_t i;
    for (i = 0; i < len; i++) {
        h ^= bytes[i];
        h *= UINT64_C(0x100000001b3);
    }
    return h;
}

static tapsim_mc_config bed(unsigned long particles, double side, uint64_t seed)
{
    tapsim_mc_config config = tapsim_mc_config_default();
    config.particles = (uint32_t)particles;
    config.box_x = side;
    config.box_z = side;
    config.seed = seed;
    return config;
}

/* Runs the operation in progress to its end in slices, as a host's main loop would. */
static void finish(tapsim_mc *sim)
{
    tapsim_mc_progress p;
    tapsim_mc_info info;
    TRY(tapsim_mc_get_info(sim, &info));
    while (info.busy) {
        TRY(tapsim_mc_advance(sim, 100000, &p));
        info.busy = !p.done;
    }
}

/* One line: the state's tap number, whether an operation is in progress, trials since creation,
 * state hash and snapshot size. */
static void print_state(const char *label, tapsim_mc *sim, long tap)
{
    tapsim_mc_info info;
    tapsim_mc_measures m;
    uint64_t hash;
    size_t bytes;
    TRY(tapsim_mc_get_info(sim, &info));
    TRY(tapsim_mc_measure(sim, &m));
    TRY(tapsim_mc_state_hash(sim, &hash));
    TRY(tapsim_mc_snapshot_size(sim, &bytes));
    printf("%s tap %ld busy %u trials %llu hash 0x%016" PRIx64 " bytes %lu\n", label, tap,
           (unsigned)info.busy, (unsigned long long)m.trials, hash, (unsigned long)bytes);
}

/* The final line of a run: hash, v and trials. Returns the hash. */
static uint64_t print_final(const char *label, tapsim_mc *sim, long taps)
{
    tapsim_mc_measures m;
    uint64_t hash;
    TRY(tapsim_mc_measure(sim, &m));
    TRY(tapsim_mc_state_hash(sim, &hash));
    printf("%s taps %ld hash 0x%016" PRIx64 " v %.17g trials %llu\n", label, taps, hash,
           m.bulk_fraction, (unsigned long long)m.trials);
    return hash;
}

static void tap(tapsim_mc *sim)
{
    tapsim_mc_progress p;
    TRY(tapsim_mc_tap(sim, TAPSIM_TAP_LIFT, GAMMA, &p));
}

/* save: pour, taps 1 .. k-1, then part of tap k's settle; write the snapshot to `path`. */
static int save(const char *path, const tapsim_mc_config *config, long k)
{
    tapsim_mc *sim = NULL;
    tapsim_mc_progress p;
    tapsim_mc_info info;
    uint8_t *bytes;
    size_t max = 0, written = 0;
    long i;
    FILE *f;

    /* Sized once from the configuration, as a firmware host would size a static buffer. */
    TRY(tapsim_mc_snapshot_max_size(config, &max));
    bytes = malloc(max);
    if (bytes == NULL) {
        fprintf(stderr, "replay: out of memory\n");
        return 1;
    }
    TRY(tapsim_mc_create(config, &sim));
    TRY(tapsim_mc_pour(sim, &p));
    for (i = 1; i < k; i++) {
        tap(sim);
    }
    /* Into tap k's settle, past a few convergence samples: the snapshot is taken mid-settle. */
    TRY(tapsim_mc_get_info(sim, &info));
    TRY(tapsim_mc_begin_tap(sim, TAPSIM_TAP_LIFT, GAMMA, &p));
    TRY(tapsim_mc_advance(sim, 3 * info.sample_every + 17, &p));
    TRY(tapsim_mc_snapshot_write(sim, bytes, max, &written));
    print_state("save", sim, k);
    f = fopen(path, "wb");
    if (f == NULL || fwrite(bytes, 1, written, f) != written || fclose(f) != 0) {
        fprintf(stderr, "replay: cannot write %s\n", path);
        return 1;
    }
    free(bytes);
    TRY(tapsim_mc_destroy(sim));
    return 0;
}

/* resume: restore `path` into a fresh simulation, finish tap k and run to `taps`; compare with the
 * uninterrupted run. */
static int resume(const char *path, const tapsim_mc_config *config, long k, long taps)
{
    tapsim_mc *sim = NULL, *straight = NULL;
    tapsim_mc_progress p;
    uint8_t *bytes;
    size_t max = 0, len;
    uint64_t resumed, uninterrupted;
    long i;
    FILE *f;

    TRY(tapsim_mc_snapshot_max_size(config, &max));
    /* One byte more than any valid snapshot, so an over-long file is seen (and refused). */
    bytes = malloc(max + 1);
    f = fopen(path, "rb");
    if (bytes == NULL || f == NULL) {
        fprintf(stderr, "replay: cannot read %s\n", path);
        return 1;
    }
    len = fread(bytes, 1, max + 1, f);
    if (ferror(f) || fclose(f) != 0) {
        fprintf(stderr, "replay: cannot read %s\n", path);
        return 1;
    }
    /* A fresh simulation of the same configuration; the snapshot replaces its whole state. */
    TRY(tapsim_mc_create(config, &sim));
    TRY(tapsim_mc_snapshot_read(sim, bytes, len));
    free(bytes);
    print_state("restore", sim, k);
    finish(sim);
    for (i = k + 1; i <= taps; i++) {
        tap(sim);
    }
    resumed = print_final("resumed", sim, taps);

    TRY(tapsim_mc_create(config, &straight));
    TRY(tapsim_mc_pour(straight, &p));
    for (i = 1; i <= taps; i++) {
        tap(straight);
    }
    uninterrupted = print_final("uninterrupted", straight, taps);
    printf("match %d\n", resumed == uninterrupted);
    TRY(tapsim_mc_destroy(sim));
    TRY(tapsim_mc_destroy(straight));
    return resumed == uninterrupted ? 0 : 1;
}

/* golden: the scenario whose hash tests/replay.rs pins. */
static int golden(void)
{
    tapsim_mc_config config = bed(500, 6.0, 20240611);
    tapsim_mc *sim = NULL;
    tapsim_mc_progress p;
    tapsim_mc_measures m;
    uint8_t *bytes;
    size_t max = 0, written = 0;
    uint64_t hash, v_bits;
    int i;

    TRY(tapsim_mc_create(&config, &sim));
    TRY(tapsim_mc_pour(sim, &p));
    for (i = 0; i < 5; i++) {
        tap(sim);
    }
    TRY(tapsim_mc_measure(sim, &m));
    TRY(tapsim_mc_state_hash(sim, &hash));
    TRY(tapsim_mc_snapshot_max_size(&config, &max));
    bytes = malloc(max);
    if (bytes == NULL) {
        fprintf(stderr, "replay: out of memory\n");
        return 1;
    }
    TRY(tapsim_mc_snapshot_write(sim, bytes, max, &written));
    memcpy(&v_bits, &m.bulk_fraction, sizeof v_bits);
    printf("golden hash 0x%016" PRIx64 " v %.17g v_bits 0x%016" PRIx64
           " trials %llu snapshot_bytes %lu snapshot_fnv 0x%016" PRIx64 "\n",
           hash, m.bulk_fraction, v_bits, (unsigned long long)m.trials, (unsigned long)written,
           fnv1a64(bytes, written));
    free(bytes);
    TRY(tapsim_mc_destroy(sim));
    return 0;
}

static int usage(void)
{
    fprintf(stderr, "usage: replay save|resume FILE [N [TAPS [K]]]\n       replay golden\n");
    return 2;
}

int main(int argc, char **argv)
{
    unsigned long particles = argc > 3 ? strtoul(argv[3], NULL, 10) : 300;
    long taps = argc > 4 ? strtol(argv[4], NULL, 10) : 3;
    long k = argc > 5 ? strtol(argv[5], NULL, 10) : 2;
    tapsim_mc_config config;

    check_version();
    if (argc == 2 && strcmp(argv[1], "golden") == 0) {
        return golden();
    }
    if (argc < 3 || argc > 6 || particles < 1 || particles > 10000000 || k < 1 || taps < k) {
        return usage();
    }
    config = bed(particles, 12.0 * sqrt((double)particles / 3456.0), SEED);
    if (strcmp(argv[1], "save") == 0) {
        return save(argv[2], &config, k);
    }
    if (strcmp(argv[1], "resume") == 0) {
        return resume(argv[2], &config, k, taps);
    }
    return usage();
}
