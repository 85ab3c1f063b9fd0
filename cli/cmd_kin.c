/* cmd_kin.c: `flexid kin`: position and orientation of every body in the base frame at a
 * configuration and optional deflections (the exact product of the chain's transforms); under
 * gravity the static deflection and the sagged pose the model is linearized at (docs/model.md,
 * "Gravity"). */
#include "cli.h"
#include "commands.h"

#include <math.h>
#include <string.h>

static const char kin_usage[] =
    "usage: flexid kin [--arm FILE] [--set NAME=VALUE]... [--params-in FILE] --at TH1,TH2,TH3\n"
    "                  [--deflect COORD=VALUE]... [--format table|csv]\n"
    "\n"
    "Position and orientation of each body (reference arm: elbow, tip) in the base frame.\n"
    "Under gravity (g != 0, linearized at the equilibrium) the pose is the sagged one of the\n"
    "static equilibrium, every rotor held at --at, and the table also lists that static\n"
    "deflection coordinate by coordinate (a buckled arm fails with exit status 1).\n"
    "--deflect sets a deflection coordinate instead (vy2 vz2 phx2 phy2 phz2 vy3 ... for the\n"
    "reference arm; lengths in arm units, end rotations as rotation vectors in radians, at most\n"
    "1e6 in magnitude; no static solve then). CSV columns:\n"
    "body,x,y,z,xx,xy,xz,yx,yy,yz,zx,zy,zz  where (xx,xy,xz) is the body's x axis.\n";

enum { OPT_DEFLECT = 2100 };

typedef struct {
    const char *defl[FLEX_MAX_COORDS];
    int ndefl;
} kin_args;

static int kin_option(void *ctx, int id, const char *arg)
{
    kin_args *a = ctx;
    if (id != OPT_DEFLECT) return EXIT_USAGE;
    if (a->ndefl == FLEX_MAX_COORDS) return cli_error("more than %d --deflect options", FLEX_MAX_COORDS);
    a->defl[a->ndefl++] = arg;
    return 0;
}

int cmd_kin(int argc, char **argv)
{
    static const struct option options[] = { { "deflect", required_argument, NULL, OPT_DEFLECT }, { NULL, 0, NULL, 0 } };
    static const cli_command cmd = { "kin", kin_usage, CO_ARM | CO_SET | CO_AT | CO_FORMAT, options, kin_option, 0, 0 };
    cli_model_opts o;
    kin_args ka = { .ndefl = 0 };
    int first, pr = cli_parse(argc, argv, &cmd, &o, &ka, &first);
    if (pr >= 0) return pr;
    if (!o.at) return cli_error("kin: --at TH1,TH2,TH3 is required");
    flex_arm *arm = cli_load_arm(&o);
    if (!arm) return EXIT_USAGE;
    int rc = EXIT_OK, nj = flex_arm_njoints(arm);
    flex_ws *ws = NULL;
    double deg[FLEX_MAX_JOINTS], th[FLEX_MAX_JOINTS], q[FLEX_MAX_COORDS] = { 0 };
    char err[256];
    if (cli_parse_angles(o.at, nj, deg, err, sizeof err)) { rc = cli_error("--at %s", err); goto done; }
    for (int j = 0; j < nj; j++) th[j] = cli_rad(deg[j]);
    for (int i = 0; i < ka.ndefl; i++) {
        const char *d = ka.defl[i], *eq = strchr(d, '=');
        char name[64];
        size_t n = eq ? (size_t)(eq - d) : 0;
        if (!eq || n == 0 || n >= sizeof name) { rc = cli_error("--deflect %s: expected COORD=VALUE", d); goto done; }
        memcpy(name, d, n);
        name[n] = '\0';
        int k = flex_arm_coord_index(arm, name), joint = 0;
        double v;
        if (k < 0) { rc = cli_error("--deflect %s: the arm has no coordinate \"%s\"", d, name); goto done; }
        flex_arm_coord_joint(arm, k, &joint);
        if (joint > 0) { rc = cli_error("--deflect %s: %s is a joint angle; give it in --at", d, name); goto done; }
        /* a deflection is small against the arm; 1e6 leaves every product of the pose finite */
        if (fio_parse_double(eq + 1, &v) || fabs(v) > 1e6) {
            rc = cli_error("--deflect %s: not a finite number of at most 1e6 in magnitude", d);
            goto done;
        }
        q[k] = v;
    }
    /* under gravity, without deflections given: the equilibrium the model is linearized at */
    if (ka.ndefl == 0 && flex_arm_gravity(arm) != 0 && flex_arm_gravity_pose(arm) == FLEX_POSE_EQUILIBRIUM) {
        const double *qs;
        if (!(ws = flex_ws_new(arm))) { rc = cli_error("out of memory"); goto done; }
        if (flex_eval(ws, th, 0) != FLEX_OK) { rc = cli_fail(EXIT_COMPUTE, "kin: %s", flex_ws_errmsg(ws)); goto done; }
        flex_static_deflection(ws, &qs);
        if (!o.csv) {
            printf("static deflection under gravity g=%g (rotors held at the commanded angles)\n", flex_arm_gravity(arm));
            for (int c = 0; c < flex_arm_ncoords(arm); c++)
                if (fabs(qs[c]) > 1e-12) printf("  %-12s %12.6f\n", flex_arm_coord_name(arm, c), qs[c]);
        }
    }
    if (o.csv) puts("body,x,y,z,xx,xy,xz,yx,yy,yz,zx,zy,zz");
    for (int b = 0; b < flex_arm_nbodies(arm); b++) {
        double p[3], r[9];
        if (ws) flex_body_frame(ws, b, p, r);
        else flex_body_pose(arm, th, q, b, p, r);
        if (o.csv) {
            printf("%s", flex_arm_body_name(arm, b));
            for (int k = 0; k < 3; k++) printf(",%.12g", p[k]);
            for (int k = 0; k < 9; k++) printf(",%.12g", r[k]);
            putchar('\n');
        } else {
            printf("%s\n  position     %12.6f %12.6f %12.6f\n", flex_arm_body_name(arm, b), p[0], p[1], p[2]);
            for (int a = 0; a < 3; a++)
                printf("  %c axis       %12.6f %12.6f %12.6f\n", 'x' + a, r[3 * a], r[3 * a + 1], r[3 * a + 2]);
        }
    }
    if (fflush(stdout) != 0 || ferror(stdout)) rc = cli_error("writing the output failed");
done:
    flex_ws_free(ws);
    flex_arm_free(arm);
    return rc;
}
