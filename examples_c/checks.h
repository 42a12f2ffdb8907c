/* Counting checks for the refusal examples (bad_input.c, dmd_bad_input.c): every EXPECT and
 * CHECK counts, every failure prints where it happened; main reports both counts. One translation
 * unit per example, so the static counters are that example's own. */
#ifndef TAPSIM_CHECKS_H
#define TAPSIM_CHECKS_H

#include <stdio.h>

#include "tapsim.h"

static unsigned checks, failures;

#define EXPECT(call, want)                                                                     \
    do {                                                                                       \
        tapsim_status got_ = (call);                                                           \
        checks++;                                                                              \
        if (got_ != (want)) {                                                                  \
            failures++;                                                                        \
            fprintf(stderr, "%s:%d: %s gave %u (%s), want %s\n", __FILE__, __LINE__, #call,    \
                    (unsigned)got_, tapsim_status_str(got_), #want);                          \
        }                                                                                      \
    } while (0)

#define CHECK(cond)                                                                            \
    do {                                                                                       \
        checks++;                                                                              \
        if (!(cond)) {                                                                         \
            failures++;                                                                        \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond);           \
        }                                                                                      \
    } while (0)

#endif
