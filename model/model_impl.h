/* model_impl.h: the model's private layout, shared by its sources: the arm (arm.c reads it),
 * the workspace (ws.c allocates it) and the internal steps of an evaluation, one file each:
 * chain.c (frames), assemble.c (M, K), blocks.c (uncoupled blocks), reduce.c (condensation and
 * eigenproblem on plain matrices), family.c (mode families), sens.c (sensitivities), eval.c
 * (the evaluation and its results). Not part of the public interface. */
#ifndef FLEX_MODEL_IMPL_H
#define FLEX_MODEL_IMPL_H

#include "flex.h"

enum { FLEX_NAMELEN = 32, FLEX_MAX_ELEMS = 96, FLEX_MAX_FIELDS = 7 };

/* Values beyond 1e50 in magnitude are refused: nothing physical in any unit system is that
 * large, and the assembly (products of up to four of them) must stay finite. */
#define FLEX_VALUE_MAX 1e50

/* A field value: a literal, or a reference to a named parameter. */
typedef struct {
    int param;       /* index into the parameter values, or -1 for a literal */
    double literal;  /* used when param < 0 */
} flex_value;

typedef enum { EL_JOINT, EL_RIGID, EL_ROTATE, EL_FLEX, EL_BODY } flex_elem_kind;

/* Field slots per kind (index into flex_elem.field). */
enum { JF_OFFSET, JF_INERTIA, JF_GEAR };                            /* joint (offset in deg) */
enum { RF_X, RF_Y, RF_Z };                                          /* rigid */
enum { TF_ANGLE };                                                  /* rotate (deg) */
enum { FF_LENGTH, FF_KBY, FF_KBZ, FF_KT };                          /* flex */
enum { BF_MASS, BF_IXX, BF_IYY, BF_IZZ, BF_IXY, BF_IXZ, BF_IYZ };  /* body */

typedef struct {
    flex_elem_kind kind;
    int line;                       /* line of the description, for messages */
    int axis;                       /* 0,1,2 = x,y,z: joint and rotate */
    int geared;                     /* joint: has a compliant gear (rotor coordinate) */
    int coord;                      /* first coordinate: joint link side; flex vy (5 follow) */
    int index;                      /* joint number (0-based) or body number */
    flex_value field[FLEX_MAX_FIELDS];
} flex_elem;

/* How a coordinate moves the chain at zero deflection. */
typedef enum {
    CO_JOINT,    /* rotation about the joint axis at the joint origin (link side) */
    CO_ROTOR,    /* rotor of a compliant gear: inertia only, no kinematics */
    CO_TRANS,    /* translation of the link end along a frame axis */
    CO_ROT       /* small rotation of the link end about a frame axis */
} flex_coord_kind;

typedef struct {
    flex_coord_kind kind;
    int elem;                       /* element it belongs to */
    int axis;                       /* frame axis for CO_TRANS/CO_ROT */
    char name[FLEX_NAMELEN + 8];
} flex_coord;

struct flex_arm_s {
    int nparams;
    char param_name[FLEX_MAX_PARAMS][FLEX_NAMELEN];
    double param_value[FLEX_MAX_PARAMS];
    int nelems, ncoords, njoints, nbodies;
    flex_elem elem[FLEX_MAX_ELEMS];
    flex_coord coord[FLEX_MAX_COORDS];
    int joint_elem[FLEX_MAX_JOINTS];    /* element of joint j */
    int body_elem[FLEX_MAX_BODIES];     /* element of body b */
    int body_ncoords[FLEX_MAX_BODIES];  /* coordinates upstream of body b (those that move it) */
    char joint_name[FLEX_MAX_JOINTS][FLEX_NAMELEN];
    char body_name[FLEX_MAX_BODIES][FLEX_NAMELEN];
    flex_value omega, gravity;
    int omega_line, gravity_line;       /* lines of the statements (0: not given) */
    char source[4096];                  /* name of the description, for messages */
    char errmsg[FLEX_ERRLEN];
};

static inline double flex_value_of(const double *pv, flex_value v)
{
    return v.param >= 0 ? pv[v.param] : v.literal;
}

/* The model's one message formatter: printf into buf[FLEX_ERRLEN]; returns st. */
flex_status flex_fail(char *buf, flex_status st, const char *fmt, ...) __attribute__((format(printf, 3, 4)));

/* Check every field of the arm with parameter values pv; FLEX_EVALUE with a message naming the
 * line and the field into msg. */
flex_status flex_arm_check(const flex_arm *arm, const double *pv, char *msg);

/* Rotation by angle (rad) about frame axis `axis`, column-major 3x3. */
void flex_axis_rotation(int axis, double angle, double r[9]);

/* ---------------------------------------------------------------- the chain (chain.c) */

/* Frames along the chain at angles theta and parameter values pv, with the link-end
 * deflections q (NULL: none; flexible transform of docs/model.md). Any output may be NULL:
 * per coordinate its world axis or direction u[3 n] and pivot o[3 n]; per body its position
 * bpos[3 nb] and orientation brot[9 nb] (axes as columns). */
void flex_chain_walk(const flex_arm *arm, const double *pv, const double *theta, const double *q,
                     double *u, double *o, double *bpos, double *brot);

/* ---------------------------------------------------------------- the workspace (ws.c) */

struct flex_ws_s {
    const flex_arm *arm;
    int n, nb;                 /* coordinates, bodies */
    unsigned locks;
    char errmsg[FLEX_ERRLEN];
    double pv[FLEX_MAX_PARAMS];      /* parameter values of the last evaluation */
    double theta[FLEX_MAX_JOINTS];   /* configuration of the last evaluation */
    char *locked;              /* per coordinate: removed by a lock */
    int have_result;           /* the last evaluation succeeded */

    /* kinematics at the configuration */
    double *u, *o;             /* per coordinate: world axis or direction (3), pivot point (3) */
    double *bpos, *brot;       /* per body: position (3), orientation (9) */
    double *jv, *jw;           /* per body: 3 x n Jacobians */
    double normal[3];          /* normal of the arm's plane (second joint's axis) */
    double *mass, *stiff;      /* n x n */

    /* blocks of active coordinates */
    int nactive, nblocks;
    int *block_of, *block_start, *block_coord;   /* block_coord: coordinates grouped by block */

    /* results, in computation order; order[] sorts them */
    int nmodes;
    double *lambda, *tshare;
    flex_family *family;
    int *order;
    double *lambda_sorted, *freq_sorted, *tshare_sorted;
    flex_family *family_sorted;
    double *shapes;            /* n x nmodes, full coordinates, computation order */
    double *red_mass, *red_stiff, *red_map;      /* R x R, R x R, n x R (block diagonal) */
    int have_shapes;

    /* scratch: one block's local matrices and the reduction's own scratch */
    double *bm, *bk, *bvec, *bmap, *bma, *bkc, *blam, *dm, *dk, *scratch;
    int *bcls, *iscratch;
};

/* ---------------------------------------------------------------- evaluation steps */

/* Jacobians of every body at the frames in ws (u, o, bpos). */
void flex_body_jacobians(flex_ws *ws);
/* M = sum rotor J e e^T + sum_b m Jv^T Jv + Jw^T (R I R^T) Jw, with parameter values pv. */
void flex_assemble_mass(const flex_ws *ws, const double *pv, double *mm);
/* K: elastic blocks of each link, gear springs, gravity Hessian, with parameter values pv. */
void flex_assemble_stiffness(const flex_ws *ws, const double *pv, double *kk);
/* Group the active coordinates into blocks that M and K do not couple. */
void flex_split_blocks(flex_ws *ws);

/* Family class of a coordinate: moves the arm out of its plane (CLASS_T), in it (CLASS_R), or
 * both (CLASS_MIXED, an axis neither parallel nor perpendicular to the plane's normal). */
enum { CLASS_T = 1, CLASS_R = 2, CLASS_MIXED = 3 };
int flex_coord_class(const flex_ws *ws, int c);
/* Tangential share of the kinetic energy of a full-coordinate shape. */
double flex_tangential_share(const flex_ws *ws, const double *phi);

/* ---------------------------------------------------------------- reduction (reduce.c) */

/* The reduction of one block on plain matrices: m and k (nb x nb, symmetric) in block-local
 * coordinates and the family class of each coordinate. Directions of m below mtol are
 * condensed away (static condensation, a Schur complement of k), and the reduced
 * symmetric-definite eigenproblem is solved. Outputs: *r kept coordinates (= modes),
 * lambda[r], *kept_class (the OR of the kept coordinates' classes); when vectors are wanted, or
 * when the kept classes mix, vec (nb x r, mass-normalized shapes in block coordinates);
 * with `want_model` also the reduced mass ma (r x r), stiffness kc (r x r) and the map
 * t (nb x r) from reduced to block coordinates. scratch holds flex_reduce_doubles(nb) doubles
 * and iscratch flex_reduce_ints(nb) ints. On failure a message into msg. */
/* The dense kernels of the reduction, LAPACK's calling conventions (column-major, lower
 * triangles, info: 0 ok, < 0 a bad argument, > 0 the routine's own failure): dpstrf, dtrtrs
 * with L^T, dpotrf, dpotrs, dsygst (itype 1), dsyev. Work: 2 n for pstrf, n x n for sygst,
 * (64 n + 64) for syev. */
typedef struct {
    const char *name;
    int (*pstrf)(int n, double *a, int lda, int *piv, int *rank, double tol, double *work);
    int (*trsm_lt)(int n, int nrhs, const double *l, int ldl, double *b, int ldb);
    int (*potrf)(int n, double *a, int lda);
    int (*potrs)(int n, int nrhs, const double *l, int ldl, double *b, int ldb);
    int (*sygst)(int n, double *a, int lda, const double *l, int ldl, double *work);
    int (*syev)(int vectors, int n, double *a, int lda, double *w, double *work);
} flex_linalg;
/* LAPACK (reduce.c), the reference; straight loops for small blocks (smallblas.c). */
extern const flex_linalg flex_linalg_lapack, flex_linalg_small;
/* The small table's symmetric eigensolver itself: Householder tridiagonalization and implicit
 * QR steps (dsyev's arguments, work n x n + 2 n; > 0 when it did not converge). */
int flex_small_eigen(int vectors, int n, double *a, int lda, double *w, double *work);
/* Blocks up to this many coordinates use the small-block kernels (bench/bench_model.c
 * measures the crossover). */
enum { FLEX_SMALL_BLOCK = 16 };

size_t flex_reduce_doubles(int nb);
size_t flex_reduce_ints(int nb);
flex_status flex_reduce(int nb, const double *m, const double *k, const int *cls, double mtol,
                        int want_vectors, int want_model, int *r, double *lambda, int *kept_class,
                        double *vec, double *ma, double *kc, double *t, double *scratch,
                        int *iscratch, char *msg);
/* The same with the given kernels (flex_reduce: the small ones up to FLEX_SMALL_BLOCK, falling
 * back to LAPACK; tests compare the two). */
flex_status flex_reduce_with(const flex_linalg *la, int nb, const double *m, const double *k, const int *cls,
                             double mtol, int want_vectors, int want_model, int *r, double *lambda,
                             int *kept_class, double *vec, double *ma, double *kc, double *t, double *scratch,
                             int *iscratch, char *msg);

#endif
