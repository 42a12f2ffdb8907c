/* Shared by the tapsim C examples: the version check every host does first, and a check macro. */
#ifndef TAPSIM_EXAMPLE_H
#define TAPSIM_EXAMPLE_H

#include <stdio.h>
#include <stdlib.h>

#include "tapsim.h"

/* Stops the program with a message when a tapsim call does not return TAPSIM_OK. */
#define TRY(call)                                                                              \
    do {                                                                                       \
        tapsim_status try_status_ = (call);                                                    \
        if (try_status_ != TAPSIM_OK) {                                                        \
            fprintf(stderr, "%s:%d: %s failed: %u (%s)\n", __FILE__, __LINE__, #call,          \
                    (unsigned)try_status_, tapsim_status_str(try_status_));                   \
            exit(1);                                                                           \
        }                                                                                      \
    } while (0)

/* The header this program was compiled with must be the library it runs with. */
static inline void check_version(void)
{
    if (tapsim_version_number() != TAPSIM_VERSION_NUMBER) {
        fprintf(stderr, "tapsim header %d.%d.%d but library %s\n", TAPSIM_VERSION_MAJOR,
                TAPSIM_VERSION_MINOR, TAPSIM_VERSION_PATCH, tapsim_version());
        exit(1);
    }
}

/* The name of a TAPSIM_OUTCOME_* value. */
static inline const char *outcome_name(uint32_t outcome)
{
    switch (outcome) {
    case TAPSIM_OUTCOME_RUNNING: return "running";
    case TAPSIM_OUTCOME_CONVERGED: return "converged";
    case TAPSIM_OUTCOME_CAPPED: return "capped";
    case TAPSIM_OUTCOME_FROZEN: return "frozen";
    case TAPSIM_OUTCOME_PLACEMENT_FAILED: return "placement_failed";
    default: return "unknown";
    }
}

#endif
