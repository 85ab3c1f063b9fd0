/* arm_impl.h: the arm's internal layout, shared by the description reader (arm.c), the
 * evaluation (eval.c) and kinematics (kin.c). Not part of the public interface. */
#ifndef FLEX_ARM_IMPL_H
#define FLEX_ARM_IMPL_H

#include "flex.h"

enum { FLEX_NAMELEN = 32, FLEX_MAX_PARAMS = 64, FLEX_MAX_ELEMS = 96, FLEX_MAX_FIELDS = 7 };

/* A field value: a literal, or a reference to a named parameter. */
typedef struct {
    int param;       /* index into arm->param_value, or -1 for a literal */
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
    char joint_name[FLEX_MAX_JOINTS][FLEX_NAMELEN];
    char body_name[FLEX_MAX_BODIES][FLEX_NAMELEN];
    flex_value omega, gravity;
    int omega_line, gravity_line;       /* lines of the statements (0: not given) */
    char source[128];                   /* name of the description, for messages */
    char errmsg[FLEX_ERRLEN];
};

/* Radians per degree. */
#define FLEX_DEG (3.14159265358979323846 / 180)

static inline double flex_value_of(const flex_arm *arm, flex_value v)
{
    return v.param >= 0 ? arm->param_value[v.param] : v.literal;
}

/* Rotation by angle (rad) about frame axis `axis`, column-major 3x3. */
void flex_axis_rotation(int axis, double angle, double r[9]);

#endif
