/* cmd_kin.c: `flexid kin`: position and orientation of every body in the base frame at a
 * configuration and optional deflections (paper eqs 5-8, flexible transform of the notes). */
#include "cli.h"
#include "commands.h"

#include <getopt.h>
#include <string.h>

static const char kin_usage[] =
    "usage: flexid kin [--arm FILE] [--set NAME=VALUE]... --at TH1,TH2,TH3\n"
    "                  [--deflect COORD=VALUE]... [--format table|csv]\n"
    "\n"
    "Position and orientation of each body (reference arm: elbow, tip) in the base frame.\n"
    "--deflect sets a deflection coordinate (vy2 vz2 phx2 phy2 phz2 vy3 ... for the reference\n"
    "arm; lengths in arm units, rotations in radians). CSV columns:\n"
    "body,x,y,z,xx,xy,xz,yx,yy,yz,zx,zy,zz  where (xx,xy,xz) is the body's x axis.\n";

enum { OPT_DEFLECT = 2100 };

int cmd_kin(int argc, char **argv)
{
    static const struct option longopts[] = {
        CLI_MODEL_LONGOPTS,
        { "deflect", required_argument, NULL, OPT_DEFLECT },
        { NULL, 0, NULL, 0 }
    };
    cli_model_opts o;
    cli_model_opts_init(&o);
    const char *defl[FLEX_MAX_COORDS];
    int ndefl = 0, c;
    opterr = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, "", longopts, NULL)) != -1) {
        if (c == OPT_HELP) { fputs(kin_usage, stdout); return EXIT_OK; }
        if (c == OPT_DEFLECT && ndefl < FLEX_MAX_COORDS) { defl[ndefl++] = optarg; continue; }
        int took = cli_model_option(&o, c, optarg);
        if (took < 0) return EXIT_USAGE;
        if (!took || c == OPT_LOCK || c == OPT_UNIT) {
            return cli_bad_option("kin", argv, kin_usage);
        }
    }
    if (optind < argc) return cli_error("kin: unexpected argument \"%s\"", argv[optind]);
    if (!o.at) return cli_error("kin: --at TH1,TH2,TH3 is required");
    flex_arm *arm = cli_load_arm(&o);
    if (!arm) return EXIT_USAGE;
    int rc = EXIT_OK, nj = flex_arm_njoints(arm);
    double deg[FLEX_MAX_JOINTS], th[FLEX_MAX_JOINTS], q[FLEX_MAX_COORDS] = { 0 };
    char err[256];
    if (cli_parse_angles(o.at, nj, deg, err, sizeof err)) { rc = cli_error("--at %s", err); goto done; }
    for (int j = 0; j < nj; j++) th[j] = cli_rad(deg[j]);
    for (int i = 0; i < ndefl; i++) {
        const char *eq = strchr(defl[i], '=');
        char name[64];
        size_t n = eq ? (size_t)(eq - defl[i]) : 0;
        if (!eq || n == 0 || n >= sizeof name) { rc = cli_error("--deflect %s: expected COORD=VALUE", defl[i]); goto done; }
        memcpy(name, defl[i], n);
        name[n] = '\0';
        int k = flex_arm_coord_index(arm, name);
        double v;
        if (k < 0) { rc = cli_error("--deflect %s: the arm has no coordinate \"%s\"", defl[i], name); goto done; }
        if (flex_arm_coord_joint(arm, k) > 0) {
            rc = cli_error("--deflect %s: %s is a joint angle; give it in --at", defl[i], name);
            goto done;
        }
        if (cli_parse_double(eq + 1, &v)) { rc = cli_error("--deflect %s: not a finite number", defl[i]); goto done; }
        q[k] = v;
    }
    if (o.csv) puts("body,x,y,z,xx,xy,xz,yx,yy,yz,zx,zy,zz");
    for (int b = 0; b < flex_arm_nbodies(arm); b++) {
        double p[3], r[9];
        flex_body_pose(arm, th, q, b, p, r);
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
done:
    flex_arm_free(arm);
    return rc;
}
