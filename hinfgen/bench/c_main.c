/* c_main.c -- benchmark of the generated controller alone (no Pinocchio): writes the
 * controller's torques for the check, then times <p>_control_law and <p>_step.
 * usage: hb_c INPUT CHECK_OUTPUT */
#include <stdio.h>
#include <stdlib.h>

#include "hb.h"

int main(int argc, char **argv)
{
    hb_input in;
    FILE *check;
    double tau[HB_MAX_DOF];
    int k, n, status;
    hb_case cases[2];
    if (argc != 3) {
        fprintf(stderr, "usage: %s INPUT CHECK_OUTPUT\n", argv[0]);
        return 2;
    }
    if (hb_read(argv[1], &in) != 0) {
        return 2;
    }
    n = in.ndof;
    if (n != hb_ndof()) {
        fprintf(stderr, "input has %d joints, controller %s has %d\n", n, hb_prefix(), hb_ndof());
        return 2;
    }
    check = fopen(argv[2], "w");
    if (!check) {
        fprintf(stderr, "cannot write %s\n", argv[2]);
        return 2;
    }
    for (k = 0; k < in.ncheck; ++k) {
        const double *x = HB_STATE(&in, k);
        hb_control_law(x, x + n, x + 2 * n, x + 3 * n, x + 4 * n, x + 5 * n, tau);
        hb_print_vector(check, "tau_hinfgen", k, tau, n);
    }
    fclose(check);
    printf("prefix %s\nndof %d\nstates %d\n", hb_prefix(), n, in.nstates);
    cases[0].name = "control_law";
    cases[0].run = hb_time_control_law;
    cases[1].name = "step";
    cases[1].run = hb_time_step;
    status = hb_run_cases(&in, cases, 2);
    free(in.states);
    return status == 0 ? 0 : 3;
}
