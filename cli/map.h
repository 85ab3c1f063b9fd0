/* map.h: the workspace map of `flexid map` (one flexible frequency over a theta2 x theta3
 * grid), shared with the design report, which draws the chosen configurations on it. */
#ifndef CLI_MAP_H
#define CLI_MAP_H

#include "cli.h"

/* Which frequency a map shows. */
typedef struct {
    long mode;           /* the mode-th flexible mode (1: the lowest), counted within family */
    long track;          /* > 0: the mode with this track id instead (followed by shape) */
    char family;         /* 't', 'r' or 0 (both) */
    unsigned locks;      /* joints locked everywhere */
} map_what;

/* z[i + n2 * j] = the frequency (times unit; NAN where there is none) at theta2 = x[i], theta3 =
 * y[j], the other joints at deg[] (deg is used as scratch and restored). 0, or an exit status
 * after a message. */
int map_grid(const flex_arm *arm, const map_what *w, double *deg, long n2, const double *x, long n3, const double *y,
             double unit, double *z);
/* The title words: "Lowest flexible mode (both families) over theta2, theta3; theta1 = 0 deg, no
 * joint locked". */
void map_title(const map_what *w, const double *deg, int njoints, char *buf, size_t len);

#endif
