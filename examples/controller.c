/* controller.c: how a controller uses the flexid model library: the arm and a workspace made
 * once at start-up (the only allocations), then at every control cycle the natural frequencies
 * at the arm's current configuration, e.g. to schedule a notch filter on the lowest flexible
 * mode. The "cycles" here read the joint angles (degrees) from standard input, one
 * configuration per line, and print the flexible frequencies in Hz with their families.
 *
 *   cc controller.c $(pkg-config --cflags --libs flexid) -o controller
 *   printf '0 60 60\n0 90 0\n' | ./controller */
#include <flex.h>

#include <stdio.h>

int main(void)
{
    flex_arm *arm = flex_arm_new();
    if (!arm || flex_arm_read_reference(arm) != FLEX_OK) {
        fprintf(stderr, "controller: %s\n", arm ? flex_arm_errmsg(arm) : "out of memory");
        flex_arm_free(arm);
        return 1;
    }
    flex_ws *ws = flex_ws_new(arm);
    if (!ws || flex_ws_set_locks(ws, 0) != FLEX_OK) {
        fprintf(stderr, "controller: cannot make the workspace\n");
        flex_arm_free(arm);
        return 1;
    }
    double hz_per_unit = flex_arm_omega(arm) / (2 * FLEX_PI), deg[3];
    int status = 0;
    while (scanf("%lf %lf %lf", &deg[0], &deg[1], &deg[2]) == 3) {
        double theta[3] = { deg[0] * FLEX_DEG, deg[1] * FLEX_DEG, deg[2] * FLEX_DEG };
        if (flex_eval(ws, theta, 0) != FLEX_OK) {   /* no allocation in here */
            fprintf(stderr, "controller: %s\n", flex_ws_errmsg(ws));
            status = 1;
            break;
        }
        const double *f = flex_freqs(ws);
        const flex_family *fam = flex_families(ws);
        printf("%g %g %g:", deg[0], deg[1], deg[2]);
        for (int m = 0; m < flex_nmodes(ws); m++)
            if (f[m] > 0) printf(" %.10g%c", f[m] * hz_per_unit, (char)fam[m]);
        putchar('\n');
    }
    flex_ws_free(ws);
    flex_arm_free(arm);
    return status;
}
