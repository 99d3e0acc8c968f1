/*
 * The paper's take-off through the C interface: 3 s at full throttle in
 * 1st gear (FC2 and FC4 at 20 bar), FC1 engaged by the pressure ramp
 * 1.5 bar -> 15 bar at 1 s -> 20 bar at 1.5 s, commands set every 1 ms
 * step. Prints FC1's lock-up time and the final speeds as `name value`
 * lines for firmware/tests/c_launch.rs, which compares them with the Rust
 * run and the adaptive reference. Also exercises the error codes.
 * Exit status 0 only if every check here passed.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "orrery_fw.h"

static int failures = 0;

#define CHECK(cond, ...)                                 \
    do {                                                 \
        if (!(cond)) {                                   \
            fprintf(stderr, "launch.c:%d: ", __LINE__);  \
            fprintf(stderr, __VA_ARGS__);                \
            fprintf(stderr, "\n");                       \
            failures++;                                  \
        }                                                \
    } while (0)

/* The FC1 take-off ramp (Pa) at time t, linear between the corners. */
static double fc1_ramp(double t) {
    static const double ts[3] = {0.0, 1.0, 1.5};
    static const double ps[3] = {1.5e5, 15e5, 20e5};
    if (t <= ts[0]) return ps[0];
    for (int k = 1; k < 3; k++)
        if (t < ts[k]) return ps[k - 1] + (ps[k] - ps[k - 1]) * (t - ts[k - 1]) / (ts[k] - ts[k - 1]);
    return ps[2];
}

static uint32_t lookup(uint32_t kind, const char *name) {
    uint32_t i = 0;
    int32_t rc = orrery_fw_lookup(kind, name, &i);
    CHECK(rc == ORRERY_FW_OK, "lookup of `%s` returned %d", name, rc);
    return i;
}

static orrery_fw_t fw; /* static storage: no heap, not on the stack */
static orrery_fw_t zeroed;

static void error_codes(void) {
    double v = 0.0;
    uint32_t i = 0;
    CHECK(orrery_fw_init(NULL) == ORRERY_FW_ERR_NULL, "init(NULL)");
    CHECK(orrery_fw_step(NULL) == ORRERY_FW_ERR_NULL, "step(NULL)");
    CHECK(orrery_fw_step(&zeroed) == ORRERY_FW_ERR_UNINIT, "step on zeroed storage");
    CHECK(orrery_fw_time(&fw, NULL) == ORRERY_FW_ERR_NULL, "time(fw, NULL)");
    CHECK(orrery_fw_set_throttle(&fw, NAN) == ORRERY_FW_ERR_NON_FINITE, "throttle NaN");
    CHECK(orrery_fw_set_throttle(&fw, 1.5) == ORRERY_FW_ERR_RANGE, "throttle 1.5");
    CHECK(orrery_fw_set_pressure(&fw, 6, 1e5) == ORRERY_FW_ERR_INDEX, "pressure of element 6");
    CHECK(orrery_fw_set_pressure(&fw, 0, -1.0) == ORRERY_FW_ERR_RANGE, "negative pressure");
    CHECK(orrery_fw_set_pressure(&fw, 0, INFINITY) == ORRERY_FW_ERR_NON_FINITE, "infinite pressure");
    CHECK(orrery_fw_state(&fw, orrery_fw_count(ORRERY_FW_STATE), &v) == ORRERY_FW_ERR_INDEX, "state index N");
    CHECK(orrery_fw_output(&fw, 100000, &v) == ORRERY_FW_ERR_INDEX, "output index");
    CHECK(orrery_fw_set_param(&fw, 100000, 1.0) == ORRERY_FW_ERR_INDEX, "param index");
    CHECK(orrery_fw_lookup(ORRERY_FW_STATE, "no_such_state", &i) == ORRERY_FW_ERR_NAME, "unknown name");
    CHECK(orrery_fw_lookup(ORRERY_FW_STATE, NULL, &i) == ORRERY_FW_ERR_NULL, "lookup(NULL)");
    CHECK(orrery_fw_lookup(99, "omega_in", &i) == ORRERY_FW_ERR_INDEX, "lookup of kind 99");
    CHECK(orrery_fw_name(ORRERY_FW_OUTPUT, 100000) == NULL, "name out of range");
    CHECK(orrery_fw_count(99) == 0, "count of kind 99");
    CHECK(orrery_fw_set_state(&fw, &v, 1) == ORRERY_FW_ERR_INDEX, "set_state with n = 1");
}

/* A failing step leaves state and time alone and says so. */
static void failing_step(void) {
    orrery_fw_t *h = &zeroed;
    CHECK(orrery_fw_init(h) == ORRERY_FW_OK, "init");
    uint32_t n = orrery_fw_count(ORRERY_FW_STATE);
    double x[64];
    CHECK(n <= 64, "%u states", n);
    for (uint32_t i = 0; i < n; i++) x[i] = 1e300; /* overflows in the first stage */
    CHECK(orrery_fw_set_state(h, x, n) == ORRERY_FW_OK, "set_state");
    CHECK(orrery_fw_set_throttle(h, 1.0) == ORRERY_FW_OK, "throttle");
    CHECK(orrery_fw_step(h) == ORRERY_FW_ERR_STEP, "a step from 1e300 everywhere fails");
    double t = -1.0, w = 0.0;
    CHECK(orrery_fw_time(h, &t) == ORRERY_FW_OK && t == 0.0, "time after the failed step: %g", t);
    CHECK(orrery_fw_state(h, 0, &w) == ORRERY_FW_OK && w == 1e300, "state after the failed step: %g", w);
    memset(h, 0, sizeof *h);
}

int main(void) {
    CHECK(orrery_fw_storage_size() == sizeof(orrery_fw_t), "storage %zu bytes in the library, %zu here",
          orrery_fw_storage_size(), sizeof(orrery_fw_t));
    CHECK(orrery_fw_init(&fw) == ORRERY_FW_OK, "init");
    error_codes();
    failing_step();

    const uint32_t slip = lookup(ORRERY_FW_OUTPUT, "slip_FC1");
    const uint32_t force = lookup(ORRERY_FW_OUTPUT, "F_N_FC1");
    const uint32_t n = orrery_fw_count(ORRERY_FW_STATE);
    CHECK(strcmp(orrery_fw_name(ORRERY_FW_STATE, lookup(ORRERY_FW_STATE, "v_vehicle")), "v_vehicle") == 0,
          "name and lookup disagree");

    /* 1st gear: FC2 (element 1) and FC4 (element 3) applied. */
    CHECK(orrery_fw_set_throttle(&fw, 1.0) == ORRERY_FW_OK, "throttle");
    CHECK(orrery_fw_set_pressure(&fw, 1, 20e5) == ORRERY_FW_OK, "FC2");
    CHECK(orrery_fw_set_pressure(&fw, 3, 20e5) == ORRERY_FW_OK, "FC4");
    /* FC1 locks when |slip| < 0.5 rad/s with clamp force and stays so. */
    double last_slipping = 0.0;
    const int steps = 3000;
    for (int k = 0; k < steps; k++) {
        double t = 0.0;
        CHECK(orrery_fw_time(&fw, &t) == ORRERY_FW_OK, "time");
        CHECK(orrery_fw_set_pressure(&fw, 0, fc1_ramp(t)) == ORRERY_FW_OK, "FC1");
        int32_t rc = orrery_fw_step(&fw);
        if (rc != ORRERY_FW_OK) {
            fprintf(stderr, "step %d at t = %g failed: %d\n", k, t, rc);
            return 1;
        }
        double s = 0.0, f = 0.0;
        CHECK(orrery_fw_output(&fw, slip, &s) == ORRERY_FW_OK, "slip");
        CHECK(orrery_fw_output(&fw, force, &f) == ORRERY_FW_OK, "force");
        if (!(fabs(s) < 0.5 && f > 0.0)) last_slipping = (k + 1) * 1e-3;
    }
    printf("lock_FC1 %.17g\n", last_slipping + 1e-3);
    for (uint32_t i = 0; i < n; i++) {
        double v = 0.0;
        CHECK(orrery_fw_state(&fw, i, &v) == ORRERY_FW_OK, "state %u", i);
        printf("%s %.17g\n", orrery_fw_name(ORRERY_FW_STATE, i), v);
    }
    if (failures) fprintf(stderr, "%d checks failed\n", failures);
    return failures ? 1 : 0;
}
