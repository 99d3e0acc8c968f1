/*
 * orrery_fw.h: the C interface of orrery-firmware (firmware/src/ffi.rs),
 * the paper's nine-speed gearbox model stepped with fixed 1 ms steps.
 *
 * Written by hand; tests/firmware_symbols.rs checks it against the static
 * library: every function declared here is defined in the archive and every
 * exported orrery_fw_* symbol is declared here, and the constants below
 * equal the Rust ones.
 *
 * The caller owns the storage (orrery_fw_t, about 20 KB, no heap) and calls
 * orrery_fw_init on it first. Every function returns ORRERY_FW_OK (0) or a
 * negative ORRERY_FW_ERR_* code; none aborts or unwinds on bad arguments.
 * A handle must not be used from two threads at once.
 *
 * Linking the host (x86-64) archive: add -Wl,--gc-sections (the host's
 * precompiled Rust core refers to rust_eh_personality from a section that
 * nothing uses). The thumbv7em-none-eabihf archive has no such reference.
 */
#ifndef ORRERY_FW_H
#define ORRERY_FW_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define ORRERY_FW_OK 0
#define ORRERY_FW_ERR_NULL (-1)      /* a pointer argument was null */
#define ORRERY_FW_ERR_UNINIT (-2)    /* the handle was not initialised */
#define ORRERY_FW_ERR_INDEX (-3)     /* index or count out of range */
#define ORRERY_FW_ERR_NON_FINITE (-4) /* NaN or infinite argument */
#define ORRERY_FW_ERR_RANGE (-5)     /* throttle outside 0..1, pressure < 0, parameter outside its bound */
#define ORRERY_FW_ERR_STEP (-6)      /* the step failed; state unchanged */
#define ORRERY_FW_ERR_NAME (-7)      /* no variable of that name */

/* Kinds of named variables. */
#define ORRERY_FW_STATE 0u
#define ORRERY_FW_INPUT 1u
#define ORRERY_FW_OUTPUT 2u
#define ORRERY_FW_PARAM 3u

#define ORRERY_FW_STORAGE_WORDS 2560

/* Opaque, 8-byte aligned storage of one instance. */
typedef struct orrery_fw {
    uint64_t words[ORRERY_FW_STORAGE_WORDS];
} orrery_fw_t;

/* sizeof(orrery_fw_t) as the library sees it. */
size_t orrery_fw_storage_size(void);

/* Take-off state (1000 rpm, FC2 and FC4 at 20 bar, at rest), t = 0,
 * default parameters, zero commands. */
int32_t orrery_fw_init(orrery_fw_t *fw);

int32_t orrery_fw_set_param(orrery_fw_t *fw, uint32_t index, double value);
int32_t orrery_fw_get_param(orrery_fw_t *fw, uint32_t index, double *value);
/* n must be orrery_fw_count(ORRERY_FW_STATE). */
int32_t orrery_fw_set_state(orrery_fw_t *fw, const double *x, uint32_t n);

/* Commands, held over the following steps. */
int32_t orrery_fw_set_throttle(orrery_fw_t *fw, double throttle);
/* element 0 = FC1 ... 5 = FC6, pressure in Pa. */
int32_t orrery_fw_set_pressure(orrery_fw_t *fw, uint32_t element, double pressure);

/* One 1 ms step. */
int32_t orrery_fw_step(orrery_fw_t *fw);

int32_t orrery_fw_time(orrery_fw_t *fw, double *t);
int32_t orrery_fw_state(orrery_fw_t *fw, uint32_t index, double *value);
int32_t orrery_fw_output(orrery_fw_t *fw, uint32_t index, double *value);

/* Names: count, name by index (static, NUL-terminated; NULL out of
 * range), index by name. */
uint32_t orrery_fw_count(uint32_t kind);
const char *orrery_fw_name(uint32_t kind, uint32_t index);
int32_t orrery_fw_lookup(uint32_t kind, const char *name, uint32_t *index);

#ifdef __cplusplus
}
#endif

#endif /* ORRERY_FW_H */
