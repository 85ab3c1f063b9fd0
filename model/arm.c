/* arm.c: the arm description (docs/arm-format.md): reading it, its named parameters and the
 * physical checks on every value, so that a fit or --set cannot build a non-physical arm. */
#include "model_impl.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

extern const char flex_reference_arm[];   /* arms/reference.arm, generated into the build */

const char *flex_reference_text(void) { return flex_reference_arm; }

const char *flex_version(void) { return FLEX_VERSION; }

flex_status flex_fail(char *buf, flex_status st, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, FLEX_ERRLEN, fmt, ap);
    va_end(ap);
    return st;
}

const char *flex_strerror(flex_status st)
{
    switch (st) {
    case FLEX_OK: return "success";
    case FLEX_EINVAL: return "invalid argument";
    case FLEX_ENOMEM: return "out of memory";
    case FLEX_EPARAM: return "unknown parameter";
    case FLEX_EVALUE: return "non-physical value";
    case FLEX_ESYNTAX: return "malformed arm description";
    case FLEX_ELAPACK: return "LAPACK failure";
    case FLEX_ELOCK: return "no such joint to lock";
    case FLEX_ELIMIT: return "arm too large";
    case FLEX_ESTATE: return "no such result: evaluate first (with shapes)";
    case FLEX_EBUCKLED: return "no stable static equilibrium under gravity (buckled)";
    }
    return "unknown status";
}

/* ---------------------------------------------------------------- statements */

/* C_POS_INF: > 0, or +inf (a gear: rigid until a finite value is set). */
typedef enum { C_ANY, C_NONNEG, C_POS, C_POS_INF } constraint;

typedef struct {
    const char *key;
    int slot;
    constraint check;
    double fallback;     /* default when absent (NAN = required) */
    const char *what;    /* for messages */
} key_spec;

typedef struct {
    const char *word;
    flex_elem_kind kind;
    int named;           /* takes a NAME after the statement word */
    int has_axis;
    key_spec keys[FLEX_MAX_FIELDS + 1];
} stmt_spec;

#define END_KEYS { NULL, 0, C_ANY, 0, NULL }
static const stmt_spec stmts[] = {
    { "joint", EL_JOINT, 1, 1, {
        { "offset", JF_OFFSET, C_ANY, 0, "joint offset" },
        { "inertia", JF_INERTIA, C_NONNEG, 0, "rotor inertia" },
        { "gear", JF_GEAR, C_POS_INF, 0, "gear stiffness" }, END_KEYS } },
    { "rigid", EL_RIGID, 0, 0, {
        { "x", RF_X, C_ANY, 0, "offset" }, { "y", RF_Y, C_ANY, 0, "offset" },
        { "z", RF_Z, C_ANY, 0, "offset" }, END_KEYS } },
    { "rotate", EL_ROTATE, 0, 1, {
        { "angle", TF_ANGLE, C_ANY, NAN, "rotation angle" }, END_KEYS } },
    /* each stiffness in one of two forms (kby or eiy, kbz or eiz, kt or gj), checked apart */
    { "flex", EL_FLEX, 1, 0, {
        { "length", FF_LENGTH, C_POS, NAN, "link length" },
        { "kby", FF_KBY, C_NONNEG, 0, "bending stiffness" },
        { "kbz", FF_KBZ, C_NONNEG, 0, "bending stiffness" },
        { "kt", FF_KT, C_NONNEG, 0, "torsional stiffness" },
        { "eiy", FF_EIY, C_NONNEG, 0, "bending rigidity" },
        { "eiz", FF_EIZ, C_NONNEG, 0, "bending rigidity" },
        { "gj", FF_GJ, C_NONNEG, 0, "torsional rigidity" }, END_KEYS } },
    { "body", EL_BODY, 1, 0, {
        { "mass", BF_MASS, C_NONNEG, 0, "mass" }, { "ixx", BF_IXX, C_NONNEG, 0, "inertia" },
        { "iyy", BF_IYY, C_NONNEG, 0, "inertia" }, { "izz", BF_IZZ, C_NONNEG, 0, "inertia" },
        { "ixy", BF_IXY, C_ANY, 0, "inertia" }, { "ixz", BF_IXZ, C_ANY, 0, "inertia" },
        { "iyz", BF_IYZ, C_ANY, 0, "inertia" }, END_KEYS } },
};
enum { NSTMTS = sizeof stmts / sizeof stmts[0] };

static const stmt_spec *spec_of(flex_elem_kind kind)
{
    for (int i = 0; i < NSTMTS; i++)
        if (stmts[i].kind == kind) return &stmts[i];
    return NULL;
}

/* ---------------------------------------------------------------- lifecycle */

flex_arm *flex_arm_new(void)
{
    flex_arm *arm = calloc(1, sizeof *arm);
    if (arm) {
        arm->omega = (flex_value){ -1, 1.0 };
        arm->gravity = (flex_value){ -1, 0.0 };
        arm->gravity_pose = FLEX_POSE_EQUILIBRIUM;
    }
    return arm;
}

void flex_arm_free(flex_arm *arm) { free(arm); }

flex_arm *flex_arm_copy(const flex_arm *arm)
{
    if (!arm) return NULL;
    flex_arm *c = malloc(sizeof *c);
    if (c) memcpy(c, arm, sizeof *c);   /* the arm is one flat block */
    return c;
}

const char *flex_arm_errmsg(const flex_arm *arm) { return arm ? arm->errmsg : ""; }
const char *flex_arm_source(const flex_arm *arm) { return arm ? arm->source : ""; }

#define fail(arm, ...) flex_fail((arm)->errmsg, __VA_ARGS__)

/* ---------------------------------------------------------------- physical checks */

static int check_value(constraint c, double v)
{
    if (c == C_POS_INF && v == INFINITY) return 1;
    if (!isfinite(v) || fabs(v) > FLEX_VALUE_MAX) return 0;
    if (c == C_NONNEG) return v >= 0;
    if (c == C_POS || c == C_POS_INF) return v > 0;
    return 1;
}

static const char *constraint_text(constraint c)
{
    switch (c) {
    case C_POS: return "> 0 and <= 1e50";
    case C_NONNEG: return ">= 0 and <= 1e50";
    case C_POS_INF: return "> 0 and <= 1e50, or inf (rigid)";
    case C_ANY: break;
    }
    return "finite, at most 1e50 in magnitude";
}

double flex_link_stiffness(const double *pv, const flex_elem *e, double k[3])
{
    double len = flex_value_of(pv, e->field[FF_LENGTH]);
    /* E I / L^3 and G J / L: the tip stiffness of the cantilever blocks (docs/model.md) */
    k[0] = e->physical & 1 ? flex_value_of(pv, e->field[FF_EIY]) / (len * len * len) : flex_value_of(pv, e->field[FF_KBY]);
    k[1] = e->physical & 2 ? flex_value_of(pv, e->field[FF_EIZ]) / (len * len * len) : flex_value_of(pv, e->field[FF_KBZ]);
    k[2] = e->physical & 4 ? flex_value_of(pv, e->field[FF_GJ]) / len : flex_value_of(pv, e->field[FF_KT]);
    return len;
}


/* An inertia tensor must be positive semi-definite (all principal minors >= 0). */
static int inertia_psd(const double *pv, const flex_elem *e)
{
    double xx = flex_value_of(pv, e->field[BF_IXX]), yy = flex_value_of(pv, e->field[BF_IYY]);
    double zz = flex_value_of(pv, e->field[BF_IZZ]), xy = flex_value_of(pv, e->field[BF_IXY]);
    double xz = flex_value_of(pv, e->field[BF_IXZ]), yz = flex_value_of(pv, e->field[BF_IYZ]);
    double tol = 1e-12 * (xx + yy + zz) * (xx + yy + zz);
    double det = xx * (yy * zz - yz * yz) - xy * (xy * zz - yz * xz) + xz * (xy * yz - yy * xz);
    return xx * yy - xy * xy >= -tol && xx * zz - xz * xz >= -tol
           && yy * zz - yz * yz >= -tol && det >= -tol * (xx + yy + zz);
}

/* Check every field of element e; on failure a message names the line and the field. */
static flex_status check_elem(const flex_arm *arm, const double *pv, const flex_elem *e, char *msg)
{
    const stmt_spec *s = spec_of(e->kind);
    for (const key_spec *k = s->keys; k->key; k++) {
        if (e->kind == EL_JOINT && k->slot == JF_GEAR && !e->geared) continue;
        double v = flex_value_of(pv, e->field[k->slot]);
        if (!check_value(k->check, v)) {
            const flex_value *fv = &e->field[k->slot];
            char via[FLEX_NAMELEN + 16] = "";
            if (fv->param >= 0) snprintf(via, sizeof via, " (parameter %s)", arm->param_name[fv->param]);
            return flex_fail(msg, FLEX_EVALUE, "%s:%d: %s %s=%g%s must be %s", arm->source, e->line,
                             k->what, k->key, v, via, constraint_text(k->check));
        }
    }
    if (e->kind == EL_FLEX) {   /* E I / L^3 from a rigidity and a short link can be too large */
        double kk[3];
        flex_link_stiffness(pv, e, kk);
        for (int i = 0; i < 3; i++)
            if (!(kk[i] <= FLEX_VALUE_MAX))
                return flex_fail(msg, FLEX_EVALUE, "%s:%d: %s stiffness %g (from %s and the length) is above 1e50",
                                 arm->source, e->line, i == 2 ? "torsional" : "bending", kk[i],
                                 i == 0 ? "eiy" : i == 1 ? "eiz" : "gj");
    }
    if (e->kind == EL_BODY && !inertia_psd(pv, e))
        return flex_fail(msg, FLEX_EVALUE, "%s:%d: inertia tensor is not positive semi-definite",
                         arm->source, e->line);
    return FLEX_OK;
}

flex_status flex_arm_check(const flex_arm *arm, const double *pv, char *msg)
{
    double om = flex_value_of(pv, arm->omega), g = flex_value_of(pv, arm->gravity);
    if (!check_value(C_POS, om))
        return flex_fail(msg, FLEX_EVALUE, "%s:%d: omega=%g must be > 0 and <= 1e50", arm->source, arm->omega_line, om);
    if (!check_value(C_ANY, g))
        return flex_fail(msg, FLEX_EVALUE, "%s:%d: gravity=%g must be finite, at most 1e50", arm->source,
                         arm->gravity_line, g);
    for (int i = 0; i < arm->nelems; i++) {
        flex_status st = check_elem(arm, pv, &arm->elem[i], msg);
        if (st) return st;
    }
    return FLEX_OK;
}

/* ---------------------------------------------------------------- parameters */

int flex_arm_nparams(const flex_arm *arm) { return arm ? arm->nparams : 0; }

const char *flex_arm_param_name(const flex_arm *arm, int i)
{
    return arm && i >= 0 && i < arm->nparams ? arm->param_name[i] : NULL;
}

int flex_arm_param_index(const flex_arm *arm, const char *name)
{
    for (int i = 0; arm && name && i < arm->nparams; i++)
        if (strcmp(arm->param_name[i], name) == 0) return i;
    return -1;
}

flex_status flex_arm_param_value(const flex_arm *arm, int i, double *value)
{
    if (!arm || !value) return FLEX_EINVAL;
    if (i < 0 || i >= arm->nparams) return FLEX_EINVAL;
    *value = arm->param_value[i];
    return FLEX_OK;
}

flex_status flex_arm_set_values(flex_arm *arm, int n, const int *index, const double *value)
{
    if (!arm) return FLEX_EINVAL;
    arm->errmsg[0] = '\0';
    if (n < 0 || (n > 0 && (!index || !value))) return fail(arm, FLEX_EINVAL, "no parameter values given");
    double pv[FLEX_MAX_PARAMS];
    memcpy(pv, arm->param_value, sizeof pv);
    for (int k = 0; k < n; k++) {
        int i = index[k];
        if (i < 0 || i >= arm->nparams) return fail(arm, FLEX_EINVAL, "parameter index %d out of range", i);
        if (isnan(value[k]) || value[k] == -INFINITY)   /* +inf: a rigid gear, checked below */
            return fail(arm, FLEX_EVALUE, "%s=%g: not a number or +inf", arm->param_name[i], value[k]);
        pv[i] = value[k];
    }
    /* checked as a whole: values that only together make a physical arm are accepted */
    flex_status st = flex_arm_check(arm, pv, arm->errmsg);
    if (!st) memcpy(arm->param_value, pv, sizeof pv);
    return st;
}

flex_status flex_arm_set_index(flex_arm *arm, int i, double value)
{
    return flex_arm_set_values(arm, 1, &i, &value);
}

flex_status flex_arm_set(flex_arm *arm, const char *name, double value)
{
    if (!arm || !name) return FLEX_EINVAL;
    int i = flex_arm_param_index(arm, name);
    if (i < 0) {
        char known[FLEX_ERRLEN / 2] = "";
        size_t used = 0;
        for (int j = 0; j < arm->nparams && used + FLEX_NAMELEN + 2 < sizeof known; j++)
            used += (size_t)snprintf(known + used, sizeof known - used, "%s%s", j ? " " : "",
                                     arm->param_name[j]);
        return fail(arm, FLEX_EPARAM, "unknown parameter '%s' (the arm has: %s)", name, known);
    }
    return flex_arm_set_index(arm, i, value);
}

flex_status flex_arm_get(const flex_arm *arm, const char *name, double *value)
{
    if (!arm || !name || !value) return FLEX_EINVAL;
    int i = flex_arm_param_index(arm, name);
    if (i < 0) return FLEX_EPARAM;
    *value = arm->param_value[i];
    return FLEX_OK;
}

/* ---------------------------------------------------------------- structure */

int flex_arm_njoints(const flex_arm *arm) { return arm ? arm->njoints : 0; }
int flex_arm_ncoords(const flex_arm *arm) { return arm ? arm->ncoords : 0; }
int flex_arm_nbodies(const flex_arm *arm) { return arm ? arm->nbodies : 0; }
double flex_arm_omega(const flex_arm *arm) { return arm ? flex_value_of(arm->param_value, arm->omega) : 0; }
double flex_arm_gravity(const flex_arm *arm) { return arm ? flex_value_of(arm->param_value, arm->gravity) : 0; }
flex_gravity_pose flex_arm_gravity_pose(const flex_arm *arm) { return arm ? arm->gravity_pose : FLEX_POSE_EQUILIBRIUM; }

flex_status flex_arm_set_gravity_pose(flex_arm *arm, flex_gravity_pose pose)
{
    if (!arm) return FLEX_EINVAL;
    arm->errmsg[0] = '\0';
    if (pose != FLEX_POSE_EQUILIBRIUM && pose != FLEX_POSE_UNDEFLECTED)
        return fail(arm, FLEX_EINVAL, "gravity pose %d: neither equilibrium nor undeflected", (int)pose);
    arm->gravity_pose = pose;
    return FLEX_OK;
}
int flex_arm_omega_param(const flex_arm *arm) { return arm ? arm->omega.param : -1; }

const char *flex_arm_coord_name(const flex_arm *arm, int i)
{
    return arm && i >= 0 && i < arm->ncoords ? arm->coord[i].name : NULL;
}

int flex_arm_coord_index(const flex_arm *arm, const char *name)
{
    for (int i = 0; arm && name && i < arm->ncoords; i++)
        if (strcmp(arm->coord[i].name, name) == 0) return i;
    return -1;
}

flex_status flex_arm_coord_joint(const flex_arm *arm, int coord, int *joint)
{
    if (!arm || !joint) return FLEX_EINVAL;
    if (coord < 0 || coord >= arm->ncoords) return FLEX_EINVAL;
    const flex_coord *c = &arm->coord[coord];
    *joint = c->kind == CO_JOINT || c->kind == CO_ROTOR ? arm->elem[c->elem].index + 1 : 0;
    return FLEX_OK;
}

const char *flex_arm_body_name(const flex_arm *arm, int b)
{
    return arm && b >= 0 && b < arm->nbodies ? arm->body_name[b] : NULL;
}

int flex_arm_body_index(const flex_arm *arm, const char *name)
{
    for (int b = 0; arm && name && b < arm->nbodies; b++)
        if (strcmp(arm->body_name[b], name) == 0) return b;
    return -1;
}

int flex_arm_joint_input(const flex_arm *arm, int joint)
{
    if (!arm || joint < 1 || joint > arm->njoints) return -1;
    return flex_input_coord(arm, arm->param_value, joint - 1);
}

/* ---------------------------------------------------------------- reading */

enum { MAX_WORDS = 16 };

static int is_identifier(const char *s)
{
    if (!isalpha((unsigned char)*s)) return 0;
    for (; *s; s++)
        if (!isalnum((unsigned char)*s) && *s != '_') return 0;
    return 1;
}

/* A finite number or +inf ("inf": a rigid gear; the checks refuse it everywhere else). */
static int parse_number(const char *s, double *v)
{
    char *end;
    errno = 0;
    *v = strtod(s, &end);
    return end != s && *end == '\0' && errno == 0 && (isfinite(*v) || *v == INFINITY);
}

/* A field value: a number, or a parameter declared earlier. */
static flex_status parse_value(flex_arm *arm, const char *s, flex_value *out, const char *where)
{
    double v;
    if (parse_number(s, &v)) { *out = (flex_value){ -1, v }; return FLEX_OK; }
    int p = flex_arm_param_index(arm, s);
    if (p >= 0) { *out = (flex_value){ p, 0 }; return FLEX_OK; }
    return fail(arm, FLEX_ESYNTAX, "%s: \"%s\" is neither a number nor a declared parameter",
                where, s);
}

static int name_taken(const flex_arm *arm, const char *name)
{
    for (int j = 0; j < arm->njoints; j++)
        if (strcmp(arm->joint_name[j], name) == 0) return 1;
    for (int b = 0; b < arm->nbodies; b++)
        if (strcmp(arm->body_name[b], name) == 0) return 1;
    return flex_arm_coord_index(arm, name) >= 0;
}

static flex_status add_coord(flex_arm *arm, flex_coord_kind kind, int axis, const char *name,
                             const char *where)
{
    if (arm->ncoords >= FLEX_MAX_COORDS)
        return fail(arm, FLEX_ELIMIT, "%s: more than %d coordinates", where, FLEX_MAX_COORDS);
    flex_coord *c = &arm->coord[arm->ncoords++];
    c->kind = kind;
    c->elem = arm->nelems;
    c->axis = axis;
    snprintf(c->name, sizeof c->name, "%s", name);
    return FLEX_OK;
}

/* One element statement: words[0] is the statement, then NAME (if named), then key=value. */
static flex_status parse_element(flex_arm *arm, const stmt_spec *s, char **words, int nw,
                                 const char *where, int line)
{
    if (arm->nelems >= FLEX_MAX_ELEMS)
        return fail(arm, FLEX_ELIMIT, "%s: more than %d elements", where, FLEX_MAX_ELEMS);
    flex_elem *e = &arm->elem[arm->nelems];
    memset(e, 0, sizeof *e);
    e->kind = s->kind;
    e->line = line;
    e->axis = -1;
    int first = 1;
    const char *name = "";
    if (s->named) {
        if (nw < 2 || strchr(words[1], '='))
            return fail(arm, FLEX_ESYNTAX, "%s: %s needs a NAME", where, s->word);
        name = words[1];
        if (strlen(name) >= FLEX_NAMELEN || !isalnum((unsigned char)name[0]))
            return fail(arm, FLEX_ESYNTAX, "%s: bad name \"%s\"", where, name);
        for (const char *p = name; *p; p++)
            if (!isalnum((unsigned char)*p) && *p != '_')
                return fail(arm, FLEX_ESYNTAX, "%s: bad name \"%s\"", where, name);
        first = 2;
    }
    int seen[FLEX_MAX_FIELDS] = { 0 };
    int axis_seen = 0;
    for (int i = first; i < nw; i++) {
        char *eq = strchr(words[i], '=');
        if (!eq || eq == words[i] || eq[1] == '\0')
            return fail(arm, FLEX_ESYNTAX, "%s: expected key=value, got \"%s\"", where, words[i]);
        *eq = '\0';
        const char *key = words[i], *val = eq + 1;
        if (s->has_axis && strcmp(key, "axis") == 0) {
            if (axis_seen++) return fail(arm, FLEX_ESYNTAX, "%s: axis given twice", where);
            if (strlen(val) != 1 || val[0] < 'x' || val[0] > 'z')
                return fail(arm, FLEX_ESYNTAX, "%s: axis=%s must be x, y or z", where, val);
            e->axis = val[0] - 'x';
            continue;
        }
        int k = 0;
        while (s->keys[k].key && strcmp(s->keys[k].key, key) != 0) k++;
        if (s->kind == EL_FLEX && (strcmp(key, "kb") == 0 || strcmp(key, "ei") == 0)) {
            int y = key[0] == 'k' ? FF_KBY : FF_EIY, z = key[0] == 'k' ? FF_KBZ : FF_EIZ;   /* both planes */
            if (seen[y]++ || seen[z]++)
                return fail(arm, FLEX_ESYNTAX, "%s: bending stiffness given twice", where);
            flex_status st = parse_value(arm, val, &e->field[y], where);
            if (st) return st;
            e->field[z] = e->field[y];
            continue;
        }
        if (!s->keys[k].key)
            return fail(arm, FLEX_ESYNTAX, "%s: unknown key \"%s\" for %s", where, key, s->word);
        int slot = s->keys[k].slot;
        if (seen[slot]++) return fail(arm, FLEX_ESYNTAX, "%s: %s given twice", where, key);
        flex_status st = parse_value(arm, val, &e->field[slot], where);
        if (st) return st;
        if (s->kind == EL_JOINT && slot == JF_GEAR) e->geared = 1;
    }
    if (s->has_axis && !axis_seen)
        return fail(arm, FLEX_ESYNTAX, "%s: %s needs axis=x|y|z", where, s->word);
    if (s->kind == EL_FLEX) {
        /* every stiffness given, in exactly one form: an omitted one is no silent free link */
        static const int stiff[3] = { FF_KBY, FF_KBZ, FF_KT }, rigid[3] = { FF_EIY, FF_EIZ, FF_GJ };
        static const char *const what[3] = { "bending along y: kby= (E I / L^3) or eiy= (E I)",
                                              "bending along z: kbz= (E I / L^3) or eiz= (E I)",
                                              "torsion: kt= (G J / L) or gj= (G J)" };
        for (int i = 0; i < 3; i++) {
            if (seen[stiff[i]] && seen[rigid[i]])
                return fail(arm, FLEX_ESYNTAX, "%s: the stiffness of %s, not both", where, what[i]);
            if (!seen[stiff[i]] && !seen[rigid[i]])
                return fail(arm, FLEX_ESYNTAX, "%s: flex needs the stiffness of %s (kb= or ei= set both "
                            "bending planes; 0 makes the link free in that direction)", where, what[i]);
            if (seen[rigid[i]]) e->physical |= 1 << i;   /* the unused form takes 0 below */
        }
    }
    for (int k = 0; s->keys[k].key; k++) {
        int slot = s->keys[k].slot;
        if (seen[slot]) continue;
        if (isnan(s->keys[k].fallback))
            return fail(arm, FLEX_ESYNTAX, "%s: %s needs %s=", where, s->word, s->keys[k].key);
        e->field[slot] = (flex_value){ -1, s->keys[k].fallback };
    }

    if (s->named && name_taken(arm, name))
        return fail(arm, FLEX_ESYNTAX, "%s: name \"%s\" used twice", where, name);
    flex_status st = FLEX_OK;
    char cname[FLEX_NAMELEN + 8];
    switch (s->kind) {
    case EL_JOINT:
        if (arm->njoints >= FLEX_MAX_JOINTS)
            return fail(arm, FLEX_ELIMIT, "%s: more than %d joints", where, FLEX_MAX_JOINTS);
        e->index = arm->njoints;
        e->coord = arm->ncoords;
        snprintf(arm->joint_name[arm->njoints], FLEX_NAMELEN, "%s", name);
        arm->joint_elem[arm->njoints++] = arm->nelems;
        snprintf(cname, sizeof cname, "%s_rotor", name);
        if (e->geared && name_taken(arm, cname))
            return fail(arm, FLEX_ESYNTAX, "%s: the rotor coordinate \"%s\" of joint %s: that name is taken", where,
                        cname, name);
        st = add_coord(arm, CO_JOINT, e->axis, name, where);
        e->rotor = e->geared ? arm->ncoords : -1;
        if (!st && e->geared) st = add_coord(arm, CO_ROTOR, e->axis, cname, where);
        break;
    case EL_FLEX: {
        static const char *const prefix[5] = { "vy", "vz", "phx", "phy", "phz" };
        static const flex_coord_kind kinds[5] = { CO_TRANS, CO_TRANS, CO_ROT, CO_ROT, CO_ROT };
        static const int axes[5] = { 1, 2, 0, 1, 2 };
        e->coord = arm->ncoords;
        for (int i = 0; i < 5 && !st; i++) {
            snprintf(cname, sizeof cname, "%s%s", prefix[i], name);
            if (name_taken(arm, cname))
                return fail(arm, FLEX_ESYNTAX, "%s: coordinate \"%s\" exists already", where, cname);
            st = add_coord(arm, kinds[i], axes[i], cname, where);
        }
        break;
    }
    case EL_BODY:
        if (arm->nbodies >= FLEX_MAX_BODIES)
            return fail(arm, FLEX_ELIMIT, "%s: more than %d bodies", where, FLEX_MAX_BODIES);
        e->index = arm->nbodies;
        snprintf(arm->body_name[arm->nbodies], FLEX_NAMELEN, "%s", name);
        arm->body_elem[arm->nbodies++] = arm->nelems;
        break;
    default:
        break;
    }
    if (st) return st;
    arm->nelems++;
    return FLEX_OK;
}

static flex_status parse_line(flex_arm *arm, char *text, const char *source, int line)
{
    char where[sizeof arm->source + 16];
    snprintf(where, sizeof where, "%s:%d", source, line);
    char *hash = strchr(text, '#');
    if (hash) *hash = '\0';
    char *words[MAX_WORDS];
    int nw = 0;
    for (char *p = text; *p;) {   /* words in place (not strtok: reading stays thread-safe) */
        while (*p && strchr(" \t\r\f\v", *p)) *p++ = '\0';
        if (!*p) break;
        if (nw == MAX_WORDS) return fail(arm, FLEX_ESYNTAX, "%s: too many words", where);
        words[nw++] = p;
        while (*p && !strchr(" \t\r\f\v", *p)) p++;
    }
    if (nw == 0) return FLEX_OK;
    for (const char *p = words[0]; *p; p++)
        if (!isprint((unsigned char)*p))
            return fail(arm, FLEX_ESYNTAX, "%s: unreadable statement (not a text file?)", where);

    if (strcmp(words[0], "param") == 0) {
        double v;
        if (nw != 3) return fail(arm, FLEX_ESYNTAX, "%s: expected: param NAME VALUE", where);
        if (!is_identifier(words[1]) || strlen(words[1]) >= FLEX_NAMELEN)
            return fail(arm, FLEX_ESYNTAX, "%s: bad parameter name \"%s\"", where, words[1]);
        if (flex_arm_param_index(arm, words[1]) >= 0)
            return fail(arm, FLEX_ESYNTAX, "%s: parameter \"%s\" declared twice", where, words[1]);
        if (!parse_number(words[2], &v))
            return fail(arm, FLEX_ESYNTAX, "%s: parameter value \"%s\" is not a finite number or inf",
                        where, words[2]);
        if (arm->nparams >= FLEX_MAX_PARAMS)
            return fail(arm, FLEX_ELIMIT, "%s: more than %d parameters", where, FLEX_MAX_PARAMS);
        snprintf(arm->param_name[arm->nparams], FLEX_NAMELEN, "%s", words[1]);
        arm->param_line[arm->nparams] = line;
        arm->param_value[arm->nparams++] = v;
        return FLEX_OK;
    }
    if (strcmp(words[0], "omega") == 0 || strcmp(words[0], "gravity") == 0) {
        int grav = words[0][0] == 'g', *seen = grav ? &arm->gravity_line : &arm->omega_line;
        if (nw != 2 && !(grav && nw == 3))
            return fail(arm, FLEX_ESYNTAX, "%s: expected: %s", where,
                        grav ? "gravity VALUE [linearize=equilibrium|undeflected]" : "omega VALUE");
        if (*seen) return fail(arm, FLEX_ESYNTAX, "%s: %s given twice (line %d)", where, words[0], *seen);
        if (nw == 3) {
            if (strcmp(words[2], "linearize=equilibrium") == 0) arm->gravity_pose = FLEX_POSE_EQUILIBRIUM;
            else if (strcmp(words[2], "linearize=undeflected") == 0) arm->gravity_pose = FLEX_POSE_UNDEFLECTED;
            else
                return fail(arm, FLEX_ESYNTAX, "%s: expected linearize=equilibrium or linearize=undeflected, got "
                            "\"%.40s\"", where, words[2]);
        }
        *seen = line;
        return parse_value(arm, words[1], grav ? &arm->gravity : &arm->omega, where);
    }
    for (int i = 0; i < NSTMTS; i++)
        if (strcmp(words[0], stmts[i].word) == 0)
            return parse_element(arm, &stmts[i], words, nw, where, line);
    return fail(arm, FLEX_ESYNTAX, "%s: unknown statement \"%.40s\"", where, words[0]);
}

/* Rotor coordinates move no body: numbered after all the others (in joint order), they stay out
 * of every body's list of coordinates, so that the loops over those see only coordinates that
 * move it, and an arm's other coordinates keep their places whether its drives have gears or not.
 * Returns the number of coordinates before the rotors. */
static int rotors_last(flex_arm *arm)
{
    flex_coord sorted[FLEX_MAX_COORDS];
    int map[FLEX_MAX_COORDS], k = 0;
    for (int pass = 0; pass < 2; pass++)
        for (int c = 0; c < arm->ncoords; c++)
            if ((arm->coord[c].kind == CO_ROTOR) == pass) {
                map[c] = k;
                sorted[k++] = arm->coord[c];
            }
    memcpy(arm->coord, sorted, (size_t)arm->ncoords * sizeof *sorted);
    int moving = 0;
    for (int c = 0; c < arm->ncoords; c++) moving += arm->coord[c].kind != CO_ROTOR;
    for (int i = 0; i < arm->nelems; i++) {
        flex_elem *e = &arm->elem[i];
        if (e->kind == EL_JOINT) {
            if (e->geared) e->rotor = map[e->rotor];
            e->coord = map[e->coord];
        } else if (e->kind == EL_FLEX) {
            e->coord = map[e->coord];   /* its five stay together */
        }
    }
    return moving;
}

/* A declared parameter that nothing uses is a mistake that would pass silently: `param g 0.3`
 * without `gravity g` leaves gravity off, a stiffness parameter a field forgot to name changes
 * nothing when set or fitted. */
static flex_status check_params_used(flex_arm *arm)
{
    for (int p = 0; p < arm->nparams; p++) {
        int used = arm->omega.param == p || arm->gravity.param == p;
        for (int i = 0; i < arm->nelems && !used; i++)   /* the slots of each element's kind only */
            for (const key_spec *k = spec_of(arm->elem[i].kind)->keys; k->key && !used; k++)
                used = arm->elem[i].field[k->slot].param == p;
        if (!used)
            return fail(arm, FLEX_ESYNTAX, "%s:%d: parameter \"%s\" is declared but no statement uses it (a parameter "
                        "acts only through a field that names it; gravity needs `gravity %s`)", arm->source,
                        arm->param_line[p], arm->param_name[p], arm->param_name[p]);
    }
    return FLEX_OK;
}

flex_status flex_arm_read(flex_arm *arm, const char *text, size_t len, const char *source)
{
    if (!arm || !text || !source) return FLEX_EINVAL;
    arm->errmsg[0] = '\0';
    if (arm->nelems || arm->nparams) return fail(arm, FLEX_EINVAL, "arm is not empty");
    snprintf(arm->source, sizeof arm->source, "%s", source);
    enum { MAX_LINE = 4096 };
    char buf[MAX_LINE];
    flex_status st = FLEX_OK;
    int line = 0;
    size_t pos = 0;
    while (pos < len && !st) {
        size_t end = pos;
        while (end < len && text[end] != '\n') end++;
        line++;
        if (memchr(text + pos, '\0', end - pos))
            st = fail(arm, FLEX_ESYNTAX, "%s:%d: NUL byte (not a text file?)", source, line);
        else if (end - pos >= MAX_LINE)
            st = fail(arm, FLEX_ESYNTAX, "%s:%d: line longer than %d bytes", source, line, MAX_LINE - 1);
        else {
            memcpy(buf, text + pos, end - pos);
            buf[end - pos] = '\0';
            st = parse_line(arm, buf, source, line);
        }
        pos = end + 1;
    }
    if (!st && arm->njoints == 0) st = fail(arm, FLEX_ESYNTAX, "%s: the arm has no joint", source);
    if (!st && arm->nbodies == 0) st = fail(arm, FLEX_ESYNTAX, "%s: the arm has no body", source);
    if (!st) st = flex_arm_check(arm, arm->param_value, arm->errmsg);
    if (!st) st = check_params_used(arm);
    int nmoving = st ? 0 : rotors_last(arm);
    for (int b = 0; !st && b < arm->nbodies; b++) {   /* the coordinates that move body b */
        int nc = 0;
        while (nc < nmoving && arm->coord[nc].elem < arm->body_elem[b]) nc++;
        arm->body_ncoords[b] = nc;
    }
    if (st) {
        char keep[FLEX_ERRLEN];
        memcpy(keep, arm->errmsg, sizeof keep);
        memset(arm, 0, sizeof *arm);
        memcpy(arm->errmsg, keep, sizeof keep);
        arm->omega = (flex_value){ -1, 1.0 };
        arm->gravity = (flex_value){ -1, 0.0 };
        arm->gravity_pose = FLEX_POSE_EQUILIBRIUM;
    }
    return st;
}

flex_status flex_arm_read_reference(flex_arm *arm)
{
    return flex_arm_read(arm, flex_reference_arm, strlen(flex_reference_arm), "reference.arm");
}

void flex_axis_rotation(int axis, double angle, double r[9])
{
    double c = cos(angle), s = sin(angle);
    int a = axis, b = (axis + 1) % 3, d = (axis + 2) % 3;
    for (int i = 0; i < 9; i++) r[i] = 0;
    r[a + 3 * a] = 1;
    r[b + 3 * b] = c;
    r[d + 3 * d] = c;
    r[d + 3 * b] = s;    /* column b (axis b) turns toward d */
    r[b + 3 * d] = -s;
}
