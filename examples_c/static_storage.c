/* A firmware-style host: the simulation lives in a static buffer and nothing touches the heap.
 *
 * Built with -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free,--wrap=posix_memalign,
 * --wrap=aligned_alloc so that every heap call of the program, libtapsim.a included, goes
 * through the counting wrappers below. It counts from tapsim_mc_init to the last tapsim call and
 * fails unless the count is zero. Output:
 *   storage need B have C
 *   pour outcome O v V
 *   tap I outcome O v V
 *   profile bins K sum S
 *   positions written W
 *   snapshot bytes B max M restored_hash_equal E
 *   heap allocations A frees F
 *
 * It uses no tapsim_mc_create / tapsim_mc_destroy, so it links against the firmware build of the
 * library too (no std, no heap: .ci/firmware.sh).
 */
#include <string.h>

#include "example.h"

#define PARTICLES 300
#define TAPS 2
/* Room for the configuration below, checked against tapsim_mc_storage_size at run time. Doubles
 * give the TAPSIM_STORAGE_ALIGN (8-byte) alignment the buffer needs. */
#define STORAGE_DOUBLES (1u << 17)
/* Room for any snapshot of the configuration below (204 + 24 N bytes), checked against
 * tapsim_mc_snapshot_max_size at run time. */
#define SNAPSHOT_BYTES 8192

static double storage[STORAGE_DOUBLES];
static double positions[3 * PARTICLES];
static double profile[4096];
static uint8_t snapshot[SNAPSHOT_BYTES];

static int counting;
static unsigned long allocations, frees;

void *__real_malloc(size_t size);
void *__real_calloc(size_t count, size_t size);
void *__real_realloc(void *p, size_t size);
void __real_free(void *p);
int __real_posix_memalign(void **p, size_t align, size_t size);
void *__real_aligned_alloc(size_t align, size_t size);

void *__wrap_malloc(size_t size)
{
    allocations += counting;
    return __real_malloc(size);
}
void *__wrap_calloc(size_t count, size_t size)
{
    allocations += counting;
    return __real_calloc(count, size);
}
void *__wrap_realloc(void *p, size_t size)
{
    allocations += counting;
    return __real_realloc(p, size);
}
void __wrap_free(void *p)
{
    frees += counting && p != NULL;
    __real_free(p);
}
int __wrap_posix_memalign(void **p, size_t align, size_t size)
{
    allocations += counting;
    return __real_posix_memalign(p, align, size);
}
void *__wrap_aligned_alloc(size_t align, size_t size)
{
    allocations += counting;
    return __real_aligned_alloc(align, size);
}

int main(void)
{
    tapsim_mc_config config;
    tapsim_mc *sim = NULL;
    tapsim_mc_progress pour, taps[TAPS];
    tapsim_mc_measures after_pour, after_tap[TAPS];
    size_t need = 0, written = 0, bins = 0, k, snapshot_max = 0, snapshot_len = 0;
    uint64_t hash = 0, restored_hash = 1;
    double sum = 0.0;
    void *probe;
    /* Called through volatile pointers so the compiler cannot elide the probe's malloc/free. */
    void *(*volatile probe_malloc)(size_t) = malloc;
    void (*volatile probe_free)(void *) = free;

    check_version();
    /* The wrappers must be live, or a zero count would prove nothing. */
    counting = 1;
    probe = probe_malloc(64);
    probe_free(probe);
    counting = 0;
    if (allocations != 1 || frees != 1) {
        fprintf(stderr, "heap wrappers not linked (-Wl,--wrap=malloc,...)\n");
        return 1;
    }
    allocations = frees = 0;

    config = tapsim_mc_config_default();
    config.particles = PARTICLES;
    config.box_x = 5.0;
    config.box_z = 5.0;
    TRY(tapsim_mc_storage_size(&config, &need));
    TRY(tapsim_mc_snapshot_max_size(&config, &snapshot_max));
    if (need > sizeof storage || snapshot_max > sizeof snapshot) {
        fprintf(stderr, "static buffer too small: need %lu and %lu bytes\n", (unsigned long)need,
                (unsigned long)snapshot_max);
        return 1;
    }

    counting = 1;
    TRY(tapsim_mc_init(storage, sizeof storage, &config, &sim));
    TRY(tapsim_mc_pour(sim, &pour));
    TRY(tapsim_mc_measure(sim, &after_pour));
    for (k = 0; k < TAPS; k++) {
        TRY(tapsim_mc_tap(sim, TAPSIM_TAP_LIFT, 0.25, &taps[k]));
        TRY(tapsim_mc_measure(sim, &after_tap[k]));
    }
    TRY(tapsim_mc_profile(sim, 0.05, profile, sizeof profile / sizeof profile[0], &bins));
    TRY(tapsim_mc_positions(sim, positions, sizeof positions / sizeof positions[0], &written));
    /* Save the state, tap once more, and restore it: the hash is the saved state's again. */
    TRY(tapsim_mc_state_hash(sim, &hash));
    TRY(tapsim_mc_snapshot_write(sim, snapshot, sizeof snapshot, &snapshot_len));
    TRY(tapsim_mc_tap(sim, TAPSIM_TAP_LIFT, 0.25, NULL));
    TRY(tapsim_mc_snapshot_read(sim, snapshot, snapshot_len));
    TRY(tapsim_mc_state_hash(sim, &restored_hash));
    counting = 0;

    for (k = 0; k < bins; k++) {
        sum += profile[k];
    }
    printf("storage need %lu have %lu\n", (unsigned long)need, (unsigned long)sizeof storage);
    printf("pour outcome %s v %.4f\n", outcome_name(pour.outcome), after_pour.bulk_fraction);
    for (k = 0; k < TAPS; k++) {
        printf("tap %lu outcome %s v %.4f\n", (unsigned long)(k + 1), outcome_name(taps[k].outcome),
               after_tap[k].bulk_fraction);
    }
    printf("profile bins %lu sum %.6f\n", (unsigned long)bins, sum);
    printf("positions written %lu\n", (unsigned long)written);
    printf("snapshot bytes %lu max %lu restored_hash_equal %d\n", (unsigned long)snapshot_len,
           (unsigned long)snapshot_max, restored_hash == hash);
    printf("heap allocations %lu frees %lu\n", allocations, frees);
    return allocations == 0 && frees == 0 && written == 3 * PARTICLES && restored_hash == hash ? 0
                                                                                                 : 1;
}
