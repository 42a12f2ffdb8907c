/* Links the no_std kernel check into a C program and runs it: exit 0 with a hash line on
 * success. Built by .ci/nostd.sh, never by Cargo. */
#include <stdint.h>
#include <stdio.h>

uint64_t tapsim_nostd_check_run(void);

int main(void) {
    uint64_t hash = tapsim_nostd_check_run();
    printf("nostd-check hash %016llx\n", (unsigned long long)hash);
    /* 0: a kernel call failed; 1: the static storage was lent twice. */
    return hash > 1 ? 0 : 1;
}
