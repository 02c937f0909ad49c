/* Repeat (FMI 2.0 Co-Simulation): out is the input text repeated n times, so a test can
 * make a String output of any length (rtcosim's database holds at most 255 bytes). */
#define TF_FMI_VERSION 2
#include "tf_common.h"

enum { VR_TIME, VR_TEXT, VR_N, VR_OUT, VR_LEN, N_VARS };

static const TfVar VARS[N_VARS] = {
    {VR_TIME, "time", TF_F64, TF_INDEPENDENT, TF_CONTINUOUS, {.f64 = 0.0}},
    {VR_TEXT, "text", TF_STR, TF_INPUT, TF_DISCRETE, {.s = "ab"}},
    {VR_N, "n", TF_I32, TF_INPUT, TF_DISCRETE, {.i32 = 1}},
    {VR_OUT, "out", TF_STR, TF_OUTPUT, TF_DISCRETE, {.s = ""}},
    {VR_LEN, "len", TF_I32, TF_OUTPUT, TF_DISCRETE, {.i32 = 0}},
};

static void calculate(TfInstance *inst) {
    TfValue *v = inst->v;
    const char *text = v[VR_TEXT].s ? v[VR_TEXT].s : "";
    size_t unit = strlen(text), n = v[VR_N].i32 > 0 ? (size_t)v[VR_N].i32 : 0;
    if (n > 100000) n = 100000;
    char *buf = malloc(unit * n + 1);
    if (!buf) return; /* out of memory: the previous value stays */
    for (size_t i = 0; i < n; i++) memcpy(buf + i * unit, text, unit);
    buf[unit * n] = '\0';
    (void)tf_set_string(inst, VR_OUT, buf);
    free(buf);
    v[VR_LEN].i32 = (int32_t)(unit * n);
}

static const TfModel TF_MODEL = {
    "Repeat", "{5b0f3d6e-3c1a-4f0e-9a51-7d2c8e6b4a10}", VARS, N_VARS, calculate, NULL, NULL, NULL,
};

#include "tf_fmi2.h"
