/* One DMD bed on several threads: a small pthreads task system handed to tapsim with
 * tapsim_dmd_set_tasks (the Box2D v3 shape: enqueue and finish callbacks, a worker count), and
 * the same bed run serially and on 1, 2, 3 and 4 workers, which must give the same state hash.
 *
 *   dmd_threads [N [POUR_STEPS [TAP_STEPS]]]   defaults: 200 spheres, 20000 pour steps, 1500 tap steps
 *
 * Output (one line each, "key value" pairs, stable for scripts):
 *   tapsim VERSION
 *   config N n pour_steps P tap_steps T parts 64
 *   serial hash 0x... contacts C floor_contacts F
 *   workers W hash 0x... enqueued E
 *   done same 1            (0, and exit status 1, if any hash differs from the serial one)
 * The bed is poured for POUR_STEPS steps (capped), or with POUR_STEPS 0 imported as a packed
 * stack of square layers (each sphere pressing on the 4 below it, the bottom layer on the floor:
 * contacts from the first step, for a short run under helgrind), then a paper tap begun and run
 * for TAP_STEPS steps; C and F are its sphere and floor contacts then. E counts the tasks handed to the pool
 * (three per step).
 *
 * The pool: W - 1 threads plus the thread calling tapsim. A task's items are cut into W ranges
 * that the threads take from a counter under a mutex; finish has the calling thread take ranges
 * too, then wait until all are done. Only mutexes and condition variables, so helgrind can check
 * it (.ci/run runs it under valgrind --tool=helgrind on a tiny bed). */
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>

#include "example.h"

#define MAX_WORKERS 16

typedef struct pool {
    pthread_mutex_t lock;
    pthread_cond_t work; /* a task was enqueued, or the pool stops */
    pthread_cond_t done; /* the last range of a task has run */
    pthread_t threads[MAX_WORKERS];
    uint32_t workers;
    /* The task being run. */
    tapsim_task_fn task;
    void *context;
    uint32_t items;
    uint32_t ranges;  /* ranges the items are cut into */
    uint32_t next;    /* next range to take */
    uint32_t left;    /* ranges not finished */
    uint64_t serial;  /* bumped per task, so a sleeping thread sees a new one */
    uint64_t enqueued;
    int stop;
} pool;

/* Takes and runs ranges of the current task until none is left; called with the lock held. */
static void take_ranges(pool *p)
{
    while (p->next < p->ranges) {
        uint32_t r = p->next++;
        uint32_t begin = (uint32_t)((uint64_t)p->items * r / p->ranges);
        uint32_t end = (uint32_t)((uint64_t)p->items * (r + 1) / p->ranges);
        tapsim_task_fn task = p->task;
        void *context = p->context;
        pthread_mutex_unlock(&p->lock);
        task(begin, end, context);
        pthread_mutex_lock(&p->lock);
        if (--p->left == 0)
            pthread_cond_broadcast(&p->done);
    }
}

static void *worker(void *arg)
{
    pool *p = arg;
    uint64_t seen = 0;
    pthread_mutex_lock(&p->lock);
    for (;;) {
        while (!p->stop && p->serial == seen)
            pthread_cond_wait(&p->work, &p->lock);
        if (p->stop)
            break;
        seen = p->serial;
        take_ranges(p);
    }
    pthread_mutex_unlock(&p->lock);
    return NULL;
}

/* tapsim's enqueue callback: publish the task, wake the threads, return the pool as the handle. */
static void *enqueue(tapsim_task_fn task, uint32_t items, uint32_t min_range, void *context,
                     void *user)
{
    pool *p = user;
    uint32_t ranges = p->workers;
    if (min_range > 0 && items / min_range < ranges)
        ranges = items / min_range > 0 ? items / min_range : 1;
    pthread_mutex_lock(&p->lock);
    p->task = task;
    p->context = context;
    p->items = items;
    p->ranges = ranges;
    p->next = 0;
    p->left = ranges;
    p->serial++;
    p->enqueued++;
    pthread_cond_broadcast(&p->work);
    pthread_mutex_unlock(&p->lock);
    return p;
}

/* tapsim's finish callback: help with the ranges, then wait for the others. */
static void finish(void *handle, void *user)
{
    pool *p = handle;
    (void)user;
    pthread_mutex_lock(&p->lock);
    take_ranges(p);
    while (p->left > 0)
        pthread_cond_wait(&p->done, &p->lock);
    pthread_mutex_unlock(&p->lock);
}

static void pool_start(pool *p, uint32_t workers)
{
    uint32_t k;
    pthread_mutex_init(&p->lock, NULL);
    pthread_cond_init(&p->work, NULL);
    pthread_cond_init(&p->done, NULL);
    p->workers = workers;
    p->serial = p->enqueued = 0;
    p->stop = 0;
    p->ranges = p->next = p->left = 0;
    for (k = 0; k + 1 < workers; k++) {
        if (pthread_create(&p->threads[k], NULL, worker, p) != 0) {
            fprintf(stderr, "pthread_create failed\n");
            exit(1);
        }
    }
}

static void pool_stop(pool *p)
{
    uint32_t k;
    pthread_mutex_lock(&p->lock);
    p->stop = 1;
    pthread_cond_broadcast(&p->work);
    pthread_mutex_unlock(&p->lock);
    for (k = 0; k + 1 < p->workers; k++)
        pthread_join(p->threads[k], NULL);
    pthread_cond_destroy(&p->done);
    pthread_cond_destroy(&p->work);
    pthread_mutex_destroy(&p->lock);
}

/* The bed: poured for pour_steps (capped), then a tap run for tap_steps; its state hash. Its
 * steps run on `p` if not NULL. */
static uint64_t run(const tapsim_dmd_config *config, int lattice, pool *p, uint64_t tap_steps,
                    tapsim_dmd_measures *m)
{
    tapsim_dmd *sim = NULL;
    tapsim_dmd_progress progress;
    uint64_t hash = 0;
    TRY(tapsim_dmd_create(config, &sim));
    if (p != NULL)
        TRY(tapsim_dmd_set_tasks(sim, enqueue, finish, p, p->workers));
    if (!lattice) {
        TRY(tapsim_dmd_pour(sim, &progress));
    } else {
        /* 5 x 5 spheres a layer, 1 d apart; layers 0.7 d apart, shifted by half a spacing, so
         * each sphere overlaps the 4 below by 0.005 d; the bottom layer 0.01 d into the floor. */
        size_t n = config->particles, i;
        double d = config->diameter;
        double *x = calloc(3 * n, sizeof *x), *zero = calloc(3 * n, sizeof *zero);
        if (x == NULL || zero == NULL) {
            fprintf(stderr, "out of memory\n");
            exit(1);
        }
        for (i = 0; i < n; i++) {
            size_t layer = i / 25, row = i % 25 / 5, col = i % 5;
            double shift = layer % 2 ? 0.5 : 0.0;
            x[3 * i] = (col + 0.25 + shift) * d;
            x[3 * i + 1] = (0.49 + 0.7 * (double)layer) * d;
            x[3 * i + 2] = (row + 0.25 + shift) * d;
        }
        TRY(tapsim_dmd_set_state(sim, x, zero, zero, 3 * n));
        free(x);
        free(zero);
    }
    TRY(tapsim_dmd_begin_tap(sim, &progress));
    TRY(tapsim_dmd_advance(sim, tap_steps, &progress));
    TRY(tapsim_dmd_state_hash(sim, &hash));
    TRY(tapsim_dmd_measure(sim, m));
    TRY(tapsim_dmd_destroy(sim));
    return hash;
}

int main(int argc, char **argv)
{
    tapsim_dmd_config config = tapsim_dmd_config_default(); /* the paper's preset */
    long n = argc > 1 ? strtol(argv[1], NULL, 10) : 200;
    long pour_steps = argc > 2 ? strtol(argv[2], NULL, 10) : 20000;
    long tap_steps = argc > 3 ? strtol(argv[3], NULL, 10) : 1500;
    tapsim_dmd_measures m;
    uint64_t serial;
    uint32_t w;
    int same = 1;

    check_version();
    if (n < 1 || n > 100000 || pour_steps < 0 || tap_steps < 1) {
        fprintf(stderr, "usage: dmd_threads [N [POUR_STEPS [TAP_STEPS]]]\n");
        return 2;
    }
    config.particles = (uint32_t)n;
    config.box_x = config.box_z = 5.0;   /* in sphere diameters */
    config.pour_fraction = 0.3;          /* placed low, so the bed lands soon */
    config.max_pour_steps = pour_steps > 0 ? (uint64_t)pour_steps : 1;
    printf("tapsim %s\n", tapsim_version());
    printf("config N %ld pour_steps %ld tap_steps %ld parts %d\n", n, pour_steps, tap_steps,
           TAPSIM_DMD_PARTS);

    serial = run(&config, pour_steps == 0, NULL, (uint64_t)tap_steps, &m);
    printf("serial hash 0x%016llx contacts %u floor_contacts %u\n", (unsigned long long)serial,
           m.pair_contacts, m.floor_contacts);
    for (w = 1; w <= 4; w++) {
        pool p;
        uint64_t hash;
        pool_start(&p, w);
        hash = run(&config, pour_steps == 0, &p, (uint64_t)tap_steps, &m);
        pool_stop(&p);
        printf("workers %u hash 0x%016llx enqueued %llu\n", w, (unsigned long long)hash,
               (unsigned long long)p.enqueued);
        same &= hash == serial;
    }
    printf("done same %d\n", same);
    return same ? 0 : 1;
}
