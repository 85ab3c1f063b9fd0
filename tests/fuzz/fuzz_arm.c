/* fuzz_arm.c: the arm description reader, and the evaluation of whatever arm it accepts: no
 * crash, no leak, no NaN frequency. */
#include "flex.h"
#include "model_helpers.h"
#include "fuzz_util.h"

#include <math.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    flex_arm *arm = flex_arm_new();
    if (!arm) return 0;
    if (flex_arm_read(arm, (const char *)data, size, "fuzz.arm") == FLEX_OK) {
        flex_ws *ws = flex_ws_new(arm);
        double th[FLEX_MAX_JOINTS];
        for (int c = 0; ws && c < 3; c++) {
            for (int j = 0; j < FLEX_MAX_JOINTS; j++) th[j] = 0.4 * c + 0.3 * j;
            flex_ws_set_locks(ws, c == 2 ? 1u : 0u);
            if (flex_eval(ws, th, c == 1 ? FLEX_WANT_SHAPES : 0) != FLEX_OK) continue;
            for (int m = 0; m < flex_nmodes(ws); m++)
                if (!isfinite(mode_freq(ws, m))) abort();   /* a finding: never NaN */
        }
        flex_ws_free(ws);
    }
    flex_arm_free(arm);
    return 0;
}
