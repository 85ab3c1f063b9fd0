/* flex.h: forward model of a lumped flexible serial arm (massless flexible links, lumped
 * bodies, rotor inertias), linearized about a configuration (under gravity, about its static
 * equilibrium there): M q'' + K q = B tau, condensed to the coordinates that carry inertia, and
 * its modes (docs/model.md).
 *
 * Conventions, said once:
 * - Angles in radians; matrices column-major (LAPACK order), element (i,j) of an n-row matrix
 *   at [i + j*n]; all quantities in the arm's own (normalized) units.
 * - Status: every function that can fail returns a flex_status; 0 is success, negative a
 *   failure. A call on a non-const handle clears the handle's message on entry and leaves one
 *   on failure (flex_arm_errmsg, flex_ws_errmsg); a call on a const handle never writes it and
 *   reports by status alone.
 * - NULL: a NULL handle or output pointer gives FLEX_EINVAL; counts of a NULL handle are 0,
 *   pointer getters return NULL; the _free functions accept NULL.
 * - Ownership: returned pointers point into the handle and stay valid until the next call that
 *   changes it (flex_eval for a workspace) or its _free.
 * - Threads: no global state. Distinct handles may be used from distinct threads at the same
 *   time; an arm may be shared by any number of workspaces in any threads while nobody changes
 *   it (set, read); a workspace belongs to one thread at a time. */
#ifndef FLEX_H
#define FLEX_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

#define FLEX_VERSION_MAJOR 0
#define FLEX_VERSION_MINOR 3
#define FLEX_VERSION_PATCH 0
#define FLEX_VERSION "0.3.0"

/* Version of the library actually linked ("0.3.0"), to compare with FLEX_VERSION. */
const char *flex_version(void);

#define FLEX_PI 3.14159265358979323846
/* Radians per degree. */
#define FLEX_DEG (FLEX_PI / 180)

/* Status codes: 0 success, negative failure. */
typedef enum {
    FLEX_OK = 0,          /* success */
    FLEX_EINVAL = -1,     /* bad argument: NULL, an index out of range (mode, parameter,
                             coordinate, body), a handle that does not fit the call */
    FLEX_ENOMEM = -2,     /* allocation failed */
    FLEX_EPARAM = -3,     /* unknown parameter name */
    FLEX_EVALUE = -4,     /* non-physical or non-finite value */
    FLEX_ESYNTAX = -5,    /* malformed arm description */
    FLEX_ELAPACK = -6,    /* a linear-algebra routine failed (message names it) */
    FLEX_ELOCK = -7,      /* lock names a joint the arm does not have */
    FLEX_ELIMIT = -8,     /* arm exceeds FLEX_MAX_COORDS, _BODIES or _JOINTS */
    FLEX_ESTATE = -9,     /* no such result yet: evaluate first, or with FLEX_WANT_SHAPES */
    FLEX_EBUCKLED = -10   /* no stable static equilibrium under gravity: followed up from g = 0,
                             the equilibrium loses stability (past the critical load) or cannot
                             be continued (the message gives the load reached) */
} flex_status;

/* A short text for a status (static storage). */
const char *flex_strerror(flex_status st);

enum {
    FLEX_MAX_COORDS = 64,   /* generalized coordinates per arm */
    FLEX_MAX_BODIES = 16,   /* lumped bodies per arm */
    FLEX_MAX_JOINTS = 16,   /* joints per arm (lock masks are bit sets) */
    FLEX_MAX_PARAMS = 64,   /* named parameters per arm */
    FLEX_ERRLEN = 4608,     /* size of error message buffers: room for a whole path and a line */
    FLEX_ASSIGN_MAX = 256   /* columns of an assignment problem */
};

/* Mode family: tangential (out of the arm's plane) or radial (in it). */
typedef enum { FLEX_FAM_T = 't', FLEX_FAM_R = 'r' } flex_family;

/* Where gravity is linearized (docs/model.md, "Gravity"). */
typedef enum {
    FLEX_POSE_EQUILIBRIUM = 0,  /* at the static equilibrium under gravity (the default): exact
                                   end rotations, K = Hessian of V there, M at the sagged pose */
    FLEX_POSE_UNDEFLECTED = 1   /* legacy: the gravity Hessian of the linear end rotation
                                   I + [phi]x at the undeflected pose, which is no equilibrium;
                                   off by 10-19% at the reference example, g = 0.3
                                   (docs/model.md, "Gravity") */
} flex_gravity_pose;

/* ---------------------------------------------------------------- arm description */

/* An arm: a chain of elements and the named parameters their fields refer to. */
typedef struct flex_arm_s flex_arm;

/* An empty arm. NULL on allocation failure. */
flex_arm *flex_arm_new(void);
void flex_arm_free(flex_arm *arm);
/* An independent copy (for another thread). NULL on allocation failure. */
flex_arm *flex_arm_copy(const flex_arm *arm);

/* Read a description (docs/arm-format.md) from text[0..len) into an empty arm. `source` names
 * the text in messages ("arms/reference.arm"). On failure the message "source:line: what" is
 * left in flex_arm_errmsg and the arm stays empty. */
flex_status flex_arm_read(flex_arm *arm, const char *text, size_t len, const char *source);
/* The built-in reference arm of the paper, Table 1 values (the text of arms/reference.arm). */
flex_status flex_arm_read_reference(flex_arm *arm);
/* The text of the built-in reference arm (static storage). */
const char *flex_reference_text(void);

/* Text of the last failure of a call on this arm ("" after a success; never NULL). */
const char *flex_arm_errmsg(const flex_arm *arm);
/* The `source` the description was read from ("" for an empty arm). */
const char *flex_arm_source(const flex_arm *arm);

/* Named parameters. Setting checks the whole arm (FLEX_EVALUE with a message for a negative
 * stiffness, mass, length, an inertia tensor that is not positive semi-definite, an infinite
 * value where only a gear stiffness may be +inf...); NaN and -inf are refused; a rejected value
 * leaves every parameter as it was. A parameter may hold +inf (a rigid gear): its value getters
 * return inf. */
flex_status flex_arm_set(flex_arm *arm, const char *name, double value);
flex_status flex_arm_set_index(flex_arm *arm, int i, double value);
/* Several parameters at once (index[n], value[n]): all are applied, then the arm is checked
 * once, so the result does not depend on their order; on failure none has changed. */
flex_status flex_arm_set_values(flex_arm *arm, int n, const int *index, const double *value);
flex_status flex_arm_get(const flex_arm *arm, const char *name, double *value);
flex_status flex_arm_param_value(const flex_arm *arm, int i, double *value);
int flex_arm_nparams(const flex_arm *arm);
/* Name of parameter i, owned by the arm; NULL if out of range. */
const char *flex_arm_param_name(const flex_arm *arm, int i);
/* Index of a named parameter, -1 if none. */
int flex_arm_param_index(const flex_arm *arm, const char *name);

/* Structure. */
int flex_arm_njoints(const flex_arm *arm);
int flex_arm_ncoords(const flex_arm *arm);
int flex_arm_nbodies(const flex_arm *arm);
/* Coordinate names ("th1", "vy2", "th2_rotor"...) and body names, owned by the arm; NULL if
 * out of range. Index lookups return -1 for an unknown name. */
const char *flex_arm_coord_name(const flex_arm *arm, int i);
int flex_arm_coord_index(const flex_arm *arm, const char *name);
/* Joint number (1-based) a coordinate belongs to (its link side or rotor), 0 for a deflection. */
flex_status flex_arm_coord_joint(const flex_arm *arm, int coord, int *joint);
const char *flex_arm_body_name(const flex_arm *arm, int b);
int flex_arm_body_index(const flex_arm *arm, const char *name);
/* Coordinate a torque on joint j (1-based) acts on: the rotor side of a compliant gear (a gear
 * of finite stiffness); the link side of a joint without a gear or with a rigid one (gear at
 * +inf, whose rotor coordinate is tied to the link side); -1 if the arm has no joint j. It
 * follows the gear's current value; the coordinates themselves never depend on a value. */
int flex_arm_joint_input(const flex_arm *arm, int joint);
/* rad/s per model frequency unit (the description's `omega`, 1 if not given; 0 for NULL). */
double flex_arm_omega(const flex_arm *arm);
/* Gravity along the base frame's -z in model units (the description's `gravity`, 0 if not
 * given or for NULL). */
double flex_arm_gravity(const flex_arm *arm);
/* Where gravity is linearized (the description's `gravity ... linearize=`; the equilibrium for
 * NULL). Setting it is FLEX_EINVAL for a value that is not a flex_gravity_pose. */
flex_gravity_pose flex_arm_gravity_pose(const flex_arm *arm);
flex_status flex_arm_set_gravity_pose(flex_arm *arm, flex_gravity_pose pose);
/* The parameter `omega` refers to (its index), -1 when it is a literal. */
int flex_arm_omega_param(const flex_arm *arm);

/* ---------------------------------------------------------------- evaluation */

/* Workspace for evaluations of one arm. Everything an evaluation needs is allocated here, so
 * flex_eval does no allocation. The arm must outlive the workspace; its parameter values may
 * change between evaluations (each evaluation takes a copy), its structure may not. */
typedef struct flex_ws_s flex_ws;

/* NULL on allocation failure or for an empty arm. */
flex_ws *flex_ws_new(const flex_arm *arm);
void flex_ws_free(flex_ws *ws);
/* Text of the last failure of a call on this workspace ("" after a success; never NULL). */
const char *flex_ws_errmsg(const flex_ws *ws);
/* The workspace's arm. */
const flex_arm *flex_ws_arm(const flex_ws *ws);

/* Joints to lock, as a bit set: bit j-1 locks joint j: its rotor is braked, i.e. the coordinate
 * a torque acts on (flex_arm_joint_input, at each evaluation) is held. For a rigid joint that
 * fixes its angle; behind a compliant gear the link side still moves on the gear spring. */
flex_status flex_ws_set_locks(flex_ws *ws, unsigned lock_mask);

/* What flex_eval computes besides frequencies. */
enum {
    FLEX_WANT_SHAPES = 1   /* mode shapes (reduced and full coordinates), reduced model */
};

/* Evaluate at joint angles theta[njoints] (radians): kinematics, M and K, condensation,
 * eigenproblem. Without gravity the arm is linearized at zero deflection. With gravity (and the
 * default FLEX_POSE_EQUILIBRIUM) it is linearized at its static equilibrium: every rotor held at
 * its commanded angle, the deflections and the link sides of compliant gears where gravity puts
 * them (flex_static_deflection); FLEX_EBUCKLED when there is no stable one. Results stay in the
 * workspace until the next call; a failed call leaves no results (flex_nmodes 0, every result
 * getter FLEX_ESTATE or NULL). */
flex_status flex_eval(flex_ws *ws, const double *theta, unsigned want);

/* Frequencies of many configurations in one call (for a controller's table or a script):
 * theta[n * njoints] radians, row after row; per configuration its signed frequencies into
 * freq[i * ld .. i * ld + nmodes) (ld >= the mode count, FLEX_MAX_COORDS always does), its
 * families likewise into family (may be NULL) and its mode count into nmodes[i] (may be NULL).
 * Stops at the first configuration that fails, its index into *failed (may be NULL; -1 when
 * none failed). The workspace holds the last configuration's evaluation. */
flex_status flex_eval_many(flex_ws *ws, int n, const double *theta, int ld, double *freq, flex_family *family,
                           int *nmodes, int *failed);

/* Results of the last successful flex_eval. */
int flex_nmodes(const flex_ws *ws);   /* = reduced dimension; 0 when there is no result */
/* Per mode, ascending: eigenvalues lambda = omega^2 (exact 0 for rigid modes), signed
 * frequencies (sqrt(lambda), 0 rigid, -sqrt(-lambda) unstable: a growth rate) and families.
 * Arrays of flex_nmodes entries; NULL when there is no result. */
const double *flex_eigenvalues(const flex_ws *ws);
const double *flex_freqs(const flex_ws *ws);
const flex_family *flex_families(const flex_ws *ws);
/* One mode (0 <= mode < nmodes, else FLEX_EINVAL). */
flex_status flex_mode_freq(const flex_ws *ws, int mode, double *freq);
flex_status flex_mode_family(const flex_ws *ws, int mode, flex_family *family);
/* Tangential share of the mode's kinetic energy, in [0,1]: each body's energy split exactly
 * with its full inertia tensor into motion along the plane's normal (translation along it,
 * rotation about in-plane axes: tangential) and in the plane, a rotor's by (axis . normal)^2;
 * continuous in the geometry, exactly 0 or 1 in a block whose coordinates all move in one family;
 * rigid modes included. The family is 't' when the share is at least 1/2. */
flex_status flex_mode_tshare(const flex_ws *ws, int mode, double *share);
/* Mass-normalized shape of a mode in full coordinates (length ncoords; locked coordinates 0),
 * pointing into the workspace. FLEX_ESTATE without FLEX_WANT_SHAPES. */
flex_status flex_mode_shape(const flex_ws *ws, int mode, const double **shape);

/* The static deflection the last evaluation linearized at: q* in full coordinates (length
 * ncoords; held rotors and rigid joints 0, joint entries relative to theta), pointing into the
 * workspace; all zero without gravity or with FLEX_POSE_UNDEFLECTED. */
flex_status flex_static_deflection(const flex_ws *ws, const double **q);

/* Linearized matrices of the last evaluation, full coordinates (ncoords x ncoords, locked
 * coordinates included: their rows and columns are what they would be if free; the rotor of a
 * rigid gear has zero rows, its inertia sits on the link side). NULL when there is no result. */
const double *flex_mass_matrix(const flex_ws *ws);
const double *flex_stiffness_matrix(const flex_ws *ws);
/* Reduced model: Ma and Kc (nmodes x nmodes) and the map T (ncoords x nmodes) with q = T a.
 * Reduced coordinates are numbered block by block, not in mode order. NULL without
 * FLEX_WANT_SHAPES. */
const double *flex_reduced_mass(const flex_ws *ws);
const double *flex_reduced_stiffness(const flex_ws *ws);
const double *flex_reduction_map(const flex_ws *ws);

/* Derivatives of the eigenvalues of the last evaluation (made with FLEX_WANT_SHAPES) with
 * respect to the arm's parameter `param`: dlambda[m] = phi_m^T (dK/dp - lambda_m dM/dp) phi_m,
 * the first-order perturbation of a simple eigenvalue with mass-normalized full shapes, for
 * every mode (rigid modes get 0). dM/dp and dK/dp come from a central difference of the
 * assembly only (no eigensolves), exact up to roundoff for parameters that enter linearly
 * (stiffnesses, masses, inertias, gravity at the undeflected pose). At a static equilibrium they
 * are total derivatives: the equilibrium moves with p, dq* / dp from K dq* / dp = -d(grad V)/dp
 * (implicit function theorem). FLEX_EVALUE for a parameter that is not finite (a rigid gear at
 * +inf: give it a finite value first). The arm is not touched. */
flex_status flex_eigen_sensitivity(flex_ws *ws, int param, double *dlambda);

/* ---------------------------------------------------------------- frequency response */

/* Output rows for frequency responses (length ncoords, after an evaluation): the response of
 * coordinate `coord`, or the displacement of body b along the base-frame direction dir. */
flex_status flex_output_coord(const flex_ws *ws, int coord, double *row);
flex_status flex_output_body(const flex_ws *ws, int b, const double dir[3], double *row);
/* Direction of body b's tangential motion (the plane's normal) and radial motion (in the plane,
 * across the link that ends at the body), base frame, at the last evaluation. FLEX_EVALUE when
 * the link lies along the normal (no in-plane direction). */
flex_status flex_body_directions(const flex_ws *ws, int b, double tangential[3], double radial[3]);

/* Receptance from the generalized force vector b (length ncoords) to the output row c, by
 * modal superposition over the modes of the last evaluation (made with FLEX_WANT_SHAPES):
 * H(w) = sum_r (c phi_r)(phi_r^T b) / (lambda_r - w^2 + 2 i zeta w_r w), modal damping zeta
 * for every flexible mode. Frequencies w[nw] in model units, from 1e-100 to 1e100 (FLEX_EINVAL
 * otherwise); re, im receive H. FLEX_EVALUE if zeta = 0 and some w is exactly a natural
 * frequency (the response is unbounded there). */
flex_status flex_frf(const flex_ws *ws, const double *c, const double *b, double zeta, int nw,
                     const double *w, double *re, double *im);

/* ---------------------------------------------------------------- kinematics */

/* Position (3) and orientation (3x3 column-major, body axes as columns) of body b in the base
 * frame at angles theta and deflections q[ncoords] (joint entries of q ignored; NULL = none),
 * by the exact product of the chain's transforms; a link end turns by the exact rotation
 * expm([phi]x) of its rotation vector (phx, phy, phz). */
flex_status flex_body_pose(const flex_arm *arm, const double *theta, const double *q, int b,
                           double pos[3], double rot[9]);

/* Coordinates of the workspace's arm (= flex_arm_ncoords). */
int flex_ws_ncoords(const flex_ws *ws);
/* Normal of the arm's plane (the second joint's axis, base frame) at the last evaluation. */
flex_status flex_plane_normal(const flex_ws *ws, double normal[3]);
/* Position and orientation (columns = body axes) of body b at the last evaluation's
 * linearization point (under gravity the sagged pose at flex_static_deflection); either output
 * may be NULL. */
flex_status flex_body_frame(const flex_ws *ws, int b, double pos[3], double rot[9]);
/* Jacobians of body b at the last evaluation: translational Jv (3 x ncoords) and angular
 * Jw (3 x ncoords), column-major; either may be NULL. */
flex_status flex_body_jacobian(const flex_ws *ws, int b, double *jv, double *jw);

/* ---------------------------------------------------------------- mode tracking */

/* Follows modes along an ordered sweep of configurations: each mode gets the track id of the
 * previous configuration's mode it resembles most (MAC weighted by M, optimal assignment), so
 * crossing branches keep their ids. New modes (more than before) get fresh ids. */
typedef struct flex_tracker_s flex_tracker;

/* NULL on allocation failure or ncoords outside 1..FLEX_MAX_COORDS. */
flex_tracker *flex_tracker_new(int ncoords);
void flex_tracker_free(flex_tracker *t);
/* Forget the previous configuration (the next step numbers modes 1..n by frequency). */
flex_status flex_tracker_reset(flex_tracker *t);
/* Make dst continue from src's state (same ncoords), e.g. to branch a raster from a column. */
flex_status flex_tracker_copy(flex_tracker *dst, const flex_tracker *src);
/* After flex_eval(ws, ..., FLEX_WANT_SHAPES): track id (>= 1) of each mode into ids[nmodes]. */
flex_status flex_tracker_step(flex_tracker *t, const flex_ws *ws, int *ids);

/* Minimum-cost assignment of nr rows to distinct columns of the nr x nc cost matrix (row-major,
 * finite entries, nr <= nc <= FLEX_ASSIGN_MAX): col_of[i] is the column of row i. Exact. */
flex_status flex_assign(int nr, int nc, const double *cost, int *col_of);

/* Modal assurance criterion of shapes a and b (length n) weighted by M (n x n); in [0,1]
 * (0 for a NULL array or a zero shape). */
double flex_mac(int n, const double *mass, const double *a, const double *b);

#ifdef __cplusplus
}
#endif

#endif
