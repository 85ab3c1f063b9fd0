/* model_impl.h: the model's private layout, shared by its sources: the arm (arm.c reads it),
 * the workspace (ws.c allocates it) and the internal steps of an evaluation, one file each:
 * chain.c (frames, rotation vectors), assemble.c (M, K), static.c (the static equilibrium under
 * gravity), blocks.c (uncoupled blocks), reduce.c (condensation and eigenproblem on plain
 * matrices), family.c (mode families), sens.c (sensitivities), eval.c (the evaluation and its
 * results). Not part of the public interface. */
#ifndef FLEX_MODEL_IMPL_H
#define FLEX_MODEL_IMPL_H

#include "flex.h"

#include <math.h>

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
enum { FF_LENGTH, FF_KBY, FF_KBZ, FF_KT, FF_EIY, FF_EIZ, FF_GJ };   /* flex */
enum { BF_MASS, BF_IXX, BF_IYY, BF_IZZ, BF_IXY, BF_IXZ, BF_IYZ };  /* body */

typedef struct {
    flex_elem_kind kind;
    int line;                       /* line of the description, for messages */
    int axis;                       /* 0,1,2 = x,y,z: joint and rotate */
    int geared;                     /* joint: has a gear field (rotor coordinate); the gear is
                                       compliant while its value is finite, rigid at +inf */
    int physical;                   /* flex: bit 0, 1, 2 set when eiy, eiz, gj give the stiffness
                                       of the y bending, z bending, torsion (else kby, kbz, kt) */
    int coord;                      /* first coordinate: joint link side; flex vy (5 follow) */
    int rotor;                      /* joint with a gear: its rotor coordinate (else -1) */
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
    int param_line[FLEX_MAX_PARAMS];    /* line of each declaration */
    int nelems, ncoords, njoints, nbodies;
    flex_elem elem[FLEX_MAX_ELEMS];
    flex_coord coord[FLEX_MAX_COORDS];
    int joint_elem[FLEX_MAX_JOINTS];    /* element of joint j */
    int body_elem[FLEX_MAX_BODIES];     /* element of body b */
    int body_ncoords[FLEX_MAX_BODIES];  /* coordinates upstream of body b (those that move it;
                                           rotors, which move no body, are numbered after all
                                           the others and never among them) */
    char joint_name[FLEX_MAX_JOINTS][FLEX_NAMELEN];
    char body_name[FLEX_MAX_BODIES][FLEX_NAMELEN];
    flex_value omega, gravity;
    int omega_line, gravity_line;       /* lines of the statements (0: not given) */
    flex_gravity_pose gravity_pose;     /* where gravity is linearized (gravity ... linearize=) */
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

/* The stiffnesses of flexible link e with parameter values pv: k[0] for deflection along y
 * (kby, or eiy / L^3), k[1] along z, k[2] torsion (kt, or gj / L); returns the length L. */
double flex_link_stiffness(const double *pv, const flex_elem *e, double k[3]);

/* The rotary inertia tensor of body element e in its own frame, column-major 3x3. */
static inline void flex_body_tensor(const double *pv, const flex_elem *e, double il[9])
{
    il[0] = flex_value_of(pv, e->field[BF_IXX]);
    il[4] = flex_value_of(pv, e->field[BF_IYY]);
    il[8] = flex_value_of(pv, e->field[BF_IZZ]);
    il[1] = il[3] = flex_value_of(pv, e->field[BF_IXY]);
    il[2] = il[6] = flex_value_of(pv, e->field[BF_IXZ]);
    il[5] = il[7] = flex_value_of(pv, e->field[BF_IYZ]);
}

/* Is the gear of joint element e rigid (a gear field at +inf) with parameter values pv? Then its
 * rotor coordinate is tied to the link side. */
static inline int flex_gear_rigid(const double *pv, const flex_elem *e)
{
    return e->geared && flex_value_of(pv, e->field[JF_GEAR]) == INFINITY;
}

/* Coordinate a torque on joint j (0-based) acts on with parameter values pv: the rotor of a
 * compliant gear, else the link side. */
static inline int flex_input_coord(const flex_arm *arm, const double *pv, int j)
{
    const flex_elem *e = &arm->elem[arm->joint_elem[j]];
    return e->geared && !flex_gear_rigid(pv, e) ? e->rotor : e->coord;
}

/* ---------------------------------------------------------------- the chain (chain.c) */

/* Frames along the chain at angles theta and parameter values pv, displaced by q (NULL: the
 * undeflected pose): the link side of a joint turns by q[its coordinate] beyond theta, a link
 * end shifts by (0, vy, vz) and turns by the exact rotation expm([phi]x) (docs/model.md,
 * "Gravity"). Any output may be NULL: per coordinate its world axis or direction u[3 n] and
 * pivot o[3 n] at that pose (for an end rotation the axis is the frame's rotation through the
 * left Jacobian of expm, so that Jv = u x (p - o), Jw = u stay exact); per body its position
 * bpos[3 nb] and orientation brot[9 nb] (axes as columns). */
void flex_chain_walk(const flex_arm *arm, const double *pv, const double *theta, const double *q,
                     double *u, double *o, double *bpos, double *brot);

/* Rotation vectors (chain.c): with th = |phi|, expm([phi]x) = I + a [phi]x + b [phi]x^2 and the
 * left Jacobian (d expm / d phi_k = [J e_k]x expm) J = I + b [phi]x + c [phi]x^2; db and dc are
 * b'(th) / th and c'(th) / th, for the derivative of J. Any output but the first may be NULL. */
void flex_rotvec_coefficients(double th, double *a, double *b, double *c, double *db, double *dc);
void flex_rotvec_exp(const double phi[3], double r[9]);
void flex_rotvec_jacobian(const double phi[3], double jl[9]);

/* ---------------------------------------------------------------- the workspace (ws.c) */

struct flex_ws_s {
    const flex_arm *arm;
    int n, nb;                 /* coordinates, bodies */
    unsigned locks;
    char errmsg[FLEX_ERRLEN];
    double pv[FLEX_MAX_PARAMS];      /* parameter values of the last evaluation */
    double theta[FLEX_MAX_JOINTS];   /* configuration of the last evaluation */
    char *locked;              /* per coordinate, at the last evaluation: 0 active, LOCK_HELD held
                                  by a lock, LOCK_TIED a rotor tied to its rigid gear's link side */
    int have_result;           /* the last evaluation succeeded */
    int equilibrium;           /* the last evaluation linearized at the static equilibrium */

    /* the static equilibrium under gravity (static.c) */
    double *qstat;             /* n: static deflection q* (0 when not solved) */
    double *qwalk;             /* n: the displacement the frames below were walked at */
    double *qnext, *qtrial;    /* n: continuation's next point, the line search's trial point */
    double *sgrad, *sstep;     /* n: Newton's gradient (all coordinates), step (free ones) */
    double *kel, *sfac;        /* n x n: elastic stiffness; Cholesky factor of the free block */
    int *sfree;                /* the coordinates free in the static solve */
    int nsfree;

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

enum { LOCK_HELD = 1, LOCK_TIED = 2 };

/* ---------------------------------------------------------------- evaluation steps */

/* Frames and Jacobians of ws at displacement ws->qwalk (the undeflected pose, q = NULL, when
 * ws->equilibrium is off, so that evaluations without gravity walk exactly as they always did). */
void flex_walk(flex_ws *ws, const double *pv);
/* Jacobians of every body at the frames in ws (u, o, bpos). */
void flex_body_jacobians(flex_ws *ws);
/* M = sum rotor J e e^T + sum_b m Jv^T Jv + Jw^T (R I R^T) Jw, with parameter values pv (a
 * rotor tied to a rigid gear puts its inertia on the link side). */
void flex_assemble_mass(const flex_ws *ws, const double *pv, double *mm);
/* The elastic stiffness: cantilever blocks of each link and compliant gear springs. */
void flex_assemble_elastic(const flex_ws *ws, const double *pv, double *kk);
/* K: the elastic stiffness plus the gravity Hessian at the frames in ws: exact (static.c) when
 * ws->equilibrium is on, else that of the undeflected pose with the linear end rotation. */
void flex_assemble_stiffness(const flex_ws *ws, const double *pv, double *kk);

/* ---------------------------------------------------------------- static equilibrium (static.c) */

/* Adds to grad (n, may be NULL) and hess (n x n, may be NULL) the gradient and Hessian of the
 * gravity potential g sum_b m_b z_b (g given: the continuation scales it) at the frames in ws
 * (walked at ws->qwalk), with exact rotations of the link ends. */
void flex_gravity_derivatives(const flex_ws *ws, const double *pv, double g, double *grad, double *hess);
/* The coordinates free in the static solve (deflections, link sides of compliant gears) into
 * ws->sfree. */
void flex_static_coords(flex_ws *ws, const double *pv);
/* Solve grad V = 0 for ws->qstat under gravity with the rotors held (Newton from the undeflected
 * pose, continuation in g when that fails); FLEX_EBUCKLED when the equilibrium followed from
 * g = 0 stops being stable. Leaves ws->qwalk = ws->qstat with the frames walked there. */
flex_status flex_static_solve(flex_ws *ws, const double *pv);
/* Cholesky factor of the free block of the n x n symmetric a into ws->sfac; 0 when it is
 * positive definite. */
int flex_static_factor(flex_ws *ws, const double *a);
/* x (length nsfree, in place) <- (free block)^-1 x with the factor of flex_static_factor. */
void flex_static_solve_factored(const flex_ws *ws, double *x);
/* Group the active coordinates into blocks that M and K do not couple. */
void flex_split_blocks(flex_ws *ws);

/* Family class of a coordinate: moves the arm out of its plane (CLASS_T), in it (CLASS_R), or
 * both (CLASS_MIXED, an axis neither parallel nor perpendicular to the plane's normal). */
enum { CLASS_T = 1, CLASS_R = 2, CLASS_MIXED = 3 };
int flex_coord_class(const flex_ws *ws, int c);
/* Tangential share of the kinetic energy of a full-coordinate shape, from the exact split of
 * each body's and rotor's energy into motion along the plane's normal and in the plane. */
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
