/* check_plplot.c: compiled where PLplot's headers are installed (make check-plplot): every
 * entry of cli/plplot_api.h has the type of PLplot's own declaration, so the table that dlopen
 * fills cannot call a function with the wrong arguments. It only compiles; nothing runs. */
#include <stddef.h>
#include <plplot.h>

#include "plplot_api.h"

#define SAME(ret, name, args)                                                                        \
    _Static_assert(__builtin_types_compatible_p(__typeof__(&c_##name), __typeof__(((plplot_api *)0)->name)), \
                   #name " differs from plplot.h");
PLPLOT_FUNCTIONS(SAME)
_Static_assert(sizeof(PLFLT) == sizeof(double), "double-precision PLplot");
#define SAME_CONSTANT(name) _Static_assert(PA_##name == PL_##name, #name " differs from plplot.h");
SAME_CONSTANT(POSITION_LEFT)
SAME_CONSTANT(POSITION_RIGHT)
SAME_CONSTANT(POSITION_TOP)
SAME_CONSTANT(POSITION_BOTTOM)
SAME_CONSTANT(POSITION_INSIDE)
SAME_CONSTANT(POSITION_OUTSIDE)
SAME_CONSTANT(POSITION_VIEWPORT)
SAME_CONSTANT(POSITION_SUBPAGE)
SAME_CONSTANT(COLORBAR_LABEL_RIGHT)
SAME_CONSTANT(COLORBAR_SHADE)
SAME_CONSTANT(COLORBAR_SHADE_LABEL)

int main(void) { return 0; }
