/* Hostile input through ofcore's C ABI: NULLs in every pointer, NaN, infinities, huge values
 * and garbage bytes in every 4-byte word of OfParams and OfMeasurements, every mode and flow
 * kind code, bad time steps, zeroed, garbage, misaligned and copied storage, and calls in the
 * wrong order. Every call must return one of its documented codes, and whenever a command is
 * due (an initialised controller, a non-NULL out) the command must be finite.
 *
 * Prints "hostile ok cases=N" and exits 0 when every case holds; prints each failure and exits 1
 * otherwise.
 *
 * Build: cc -std=c99 -O2 -Iinclude c/hostile_input.c libofcore.a -lm -o hostile */
#include "ofcore.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static long cases = 0;
static long failures = 0;

static void expect(int ok, const char *what, long detail) {
    cases++;
    if (!ok) {
        failures++;
        if (failures <= 20) fprintf(stderr, "FAIL: %s (%ld)\n", what, detail);
    }
}

static int finite3(OfVec3 v) { return isfinite(v.x) && isfinite(v.y) && isfinite(v.z); }

static int finite_output(const OfOutput *o) {
    return isfinite(o->thrust_n) && finite3(o->attitude_sp_rad) && finite3(o->torque_body_nm) &&
           finite3(o->force_ned_n) && finite3(o->force_limited_ned_n) && finite3(o->w_ned_1_s) &&
           isfinite(o->k_i_1_s) && finite3(o->flow_bias_ned_1_s);
}

static int is_code(int32_t s) { return s >= OF_OK && s <= OF_ERR_MISALIGNED; }

/* A measurement with everything present and plausible. */
static void good_measurements(OfMeasurements *m) {
    of_measurements_none(m);
    m->has_attitude = 1;
    m->has_rates = 1;
    m->flow_kind = OF_FLOW_KIND_NED;
    m->flow_quality = 200;
    m->w_ned_1_s = (OfVec3){-0.05f, 0.02f, 0.01f};
    m->has_target = 1;
    m->target_bearing_body = (OfVec3){-1.0f, -1.0f, 1.0f};
    m->obstacles[0].valid = 1;
    m->obstacles[0].bearing_body = (OfVec3){1.0f, 0.0f, 0.5f};
    m->obstacles[0].w_ned_1_s = (OfVec3){-0.1f, 0.0f, 0.0f};
    m->has_height = 1;
    m->height_m = 10.0f;
}

static const float NASTY[] = {NAN, INFINITY, -INFINITY, 3.0e38f, -3.0e38f, 1e-45f, -1.0f, 0.0f, 1e10f};
#define N_NASTY (sizeof NASTY / sizeof NASTY[0])

/* Write `v` into the 4-byte word `w` of the object at `p`. */
static void poke(void *p, size_t w, float v) { memcpy((unsigned char *)p + 4 * w, &v, 4); }

static void nulls(void) {
    OfController c;
    OfParams p;
    OfMeasurements m;
    OfOutput o;
    float g, kp, ki;
    const float a[4] = {1, 0, 0, 1}, b[2] = {0, 0}, q[4] = {1, 0, 0, 0};
    OfVec3 w, zero = {0, 0, 0};
    of_params_paper(&p);
    of_measurements_none(&m);
    expect(of_params_paper(NULL) == OF_ERR_NULL_POINTER, "params_paper NULL", 0);
    expect(of_params_check(NULL) == OF_ERR_NULL_POINTER, "params_check NULL", 0);
    expect(of_measurements_none(NULL) == OF_ERR_NULL_POINTER, "measurements_none NULL", 0);
    expect(of_controller_init(NULL, &p) == OF_ERR_NULL_POINTER, "init NULL ctrl", 0);
    expect(of_controller_init(&c, NULL) == OF_ERR_NULL_POINTER, "init NULL params", 0);
    expect(of_controller_reset(NULL) == OF_ERR_NULL_POINTER, "reset NULL", 0);
    expect(of_controller_update(NULL, &m, OF_MODE_TRACKING, 0.01f, &o) == OF_ERR_NULL_POINTER, "update NULL ctrl", 0);
    expect(of_controller_init(&c, &p) == OF_OK, "init", 0);
    expect(of_controller_update(&c, NULL, OF_MODE_TRACKING, 0.01f, &o) == OF_ERR_NULL_POINTER && finite_output(&o),
           "update NULL meas gives a finite command", 0);
    expect(of_controller_update(&c, &m, OF_MODE_TRACKING, 0.01f, NULL) == OF_ERR_NULL_POINTER, "update NULL out", 0);
    expect(of_controller_gamma(NULL, 0, &g) == OF_ERR_NULL_POINTER, "gamma NULL ctrl", 0);
    expect(of_controller_gamma(&c, 0, NULL) != OF_OK, "gamma NULL out", 0);
    expect(of_design_tracking_gains(0.5f, 5.0f, 0.7f, NULL, &ki) == OF_ERR_NULL_POINTER, "gains NULL kp", 0);
    expect(of_design_tracking_gains(0.5f, 5.0f, 0.7f, &kp, NULL) == OF_ERR_NULL_POINTER, "gains NULL ki", 0);
    expect(of_flow_from_affine(NULL, &b, 0.04f, zero, &q, 300.0f, &w) == OF_ERR_NULL_POINTER, "flow NULL a", 0);
    expect(of_flow_from_affine(&a, NULL, 0.04f, zero, &q, 300.0f, &w) == OF_ERR_NULL_POINTER, "flow NULL b", 0);
    expect(of_flow_from_affine(&a, &b, 0.04f, zero, NULL, 300.0f, &w) == OF_ERR_NULL_POINTER, "flow NULL q", 0);
    expect(of_flow_from_affine(&a, &b, 0.04f, zero, &q, 300.0f, NULL) == OF_ERR_NULL_POINTER, "flow NULL out", 0);
}

/* Every word of OfParams, every nasty value: refused, or a controller whose commands are finite. */
static void params(void) {
    OfParams good;
    OfMeasurements m;
    of_params_paper(&good);
    good.obstacles[0].enabled = 1;
    good.obstacles[0].alpha = 0.1f;
    good.obstacles[0].k_o_m_s2 = 21.0f;
    good_measurements(&m);
    for (size_t w = 0; w < sizeof(OfParams) / 4; ++w) {
        for (size_t v = 0; v < N_NASTY; ++v) {
            OfParams p = good;
            OfController c;
            OfOutput o;
            poke(&p, w, NASTY[v]);
            int32_t check = of_params_check(&p);
            int32_t init = of_controller_init(&c, &p);
            expect(check == init && (init == OF_OK || init == OF_ERR_BAD_PARAMS), "params word", (long)(w * 100 + v));
            if (init != OF_OK) {
                expect(of_controller_update(&c, &m, OF_MODE_TRACKING, 0.01f, &o) == OF_ERR_NOT_INITIALISED,
                       "refused params leave the storage uninitialised", (long)w);
                continue;
            }
            /* A tiny validity.max_dt_s makes every step a bad one: BAD_INPUT, still a command. */
            for (int k = 0; k < 4; ++k) {
                int32_t s = of_controller_update(&c, &m, (uint8_t)(k % 4), 0.01f, &o);
                expect((s == OF_OK || (s == OF_ERR_BAD_INPUT && o.bad_dt)) && finite_output(&o),
                       "accepted params give finite commands", (long)(w * 100 + v));
            }
        }
    }
}

/* Every word of OfMeasurements, every nasty value; every mode and flow-kind code; bad steps. */
static void measurements(void) {
    OfParams p;
    OfController c;
    OfOutput o;
    of_params_paper(&p);
    p.obstacles[0].enabled = 1;
    p.obstacles[0].alpha = 0.1f;
    p.obstacles[0].k_o_m_s2 = 21.0f;
    expect(of_controller_init(&c, &p) == OF_OK, "init", 0);
    for (size_t w = 0; w < sizeof(OfMeasurements) / 4; ++w) {
        for (size_t v = 0; v < N_NASTY; ++v) {
            OfMeasurements m;
            good_measurements(&m);
            poke(&m, w, NASTY[v]);
            int32_t s = of_controller_update(&c, &m, OF_MODE_TRACKING_WITH_AVOIDANCE, 0.01f, &o);
            expect((s == OF_OK || s == OF_ERR_BAD_INPUT) && finite_output(&o), "measurement word", (long)(w * 100 + v));
        }
    }
    for (int code = 0; code < 256; ++code) {
        OfMeasurements m;
        good_measurements(&m);
        int32_t s = of_controller_update(&c, &m, (uint8_t)code, 0.01f, &o);
        expect((code <= OF_MODE_HOVER ? s == OF_OK : s == OF_ERR_BAD_INPUT) && finite_output(&o), "mode code", code);
        m.flow_kind = (uint8_t)code;
        s = of_controller_update(&c, &m, OF_MODE_TRACKING, 0.01f, &o);
        expect((code <= OF_FLOW_KIND_AFFINE ? s == OF_OK : s == OF_ERR_BAD_INPUT) && finite_output(&o), "flow kind", code);
    }
    const float steps[] = {0.0f, -1.0f, NAN, INFINITY, -INFINITY, 2.0f, 1e30f};
    for (size_t k = 0; k < sizeof steps / sizeof steps[0]; ++k) {
        OfMeasurements m;
        good_measurements(&m);
        int32_t s = of_controller_update(&c, &m, OF_MODE_TRACKING, steps[k], &o);
        expect(s == OF_ERR_BAD_INPUT && o.bad_dt && finite_output(&o), "bad time step", (long)k);
    }
    float g;
    expect(of_controller_gamma(&c, 0, &g) == OF_OK && isfinite(g), "gamma of slot 0", 0);
    expect(of_controller_gamma(&c, 1, &g) == OF_ERR_BAD_INPUT, "gamma of an unused slot", 1);
    expect(of_controller_gamma(&c, 4000000000u, &g) == OF_ERR_BAD_INPUT, "gamma out of range", 2);
}

/* Zeroed, garbage, misaligned and copied storage; calls before init. */
static void storage(void) {
    OfParams p;
    OfMeasurements m;
    OfOutput o;
    float g;
    of_params_paper(&p);
    good_measurements(&m);
    static OfController zeroed; /* a C static: zeroed */
    expect(of_controller_update(&zeroed, &m, OF_MODE_TRACKING, 0.01f, &o) == OF_ERR_NOT_INITIALISED, "zeroed", 0);
    expect(of_controller_reset(&zeroed) == OF_ERR_NOT_INITIALISED, "reset before init", 0);
    expect(of_controller_gamma(&zeroed, 0, &g) == OF_ERR_NOT_INITIALISED, "gamma before init", 0);
    OfController *garbage = malloc(sizeof(OfController));
    if (!garbage) return;
    for (int pattern = 0; pattern < 256; pattern += 17) {
        memset(garbage, pattern, sizeof(OfController));
        expect(of_controller_update(garbage, &m, OF_MODE_TRACKING, 0.01f, &o) == OF_ERR_NOT_INITIALISED, "garbage", pattern);
    }
    unsigned char *raw = malloc(sizeof(OfController) + 32);
    if (!raw) return;
    unsigned char *base = raw + (16 - ((uintptr_t)raw % 16)) % 16;
    for (int off = 1; off < 16; ++off) {
        OfController *mis = (OfController *)(void *)(base + off);
        expect(of_controller_init(mis, &p) == OF_ERR_MISALIGNED, "misaligned init", off);
        expect(of_controller_update(mis, &m, OF_MODE_TRACKING, 0.01f, &o) == OF_ERR_MISALIGNED, "misaligned update", off);
    }
    OfController a, b;
    expect(of_controller_init(&a, &p) == OF_OK, "init a", 0);
    memcpy(&b, &a, sizeof a);
    expect(of_controller_update(&b, &m, OF_MODE_TRACKING, 0.01f, &o) == OF_ERR_NOT_INITIALISED, "copied storage", 0);
    expect(of_controller_update(&a, &m, OF_MODE_TRACKING, 0.01f, &o) == OF_OK, "the original still works", 0);
    expect(of_controller_init(&a, &p) == OF_OK, "init twice", 0);
    p.mass_kg = -1.0f;
    expect(of_controller_init(&a, &p) == OF_ERR_BAD_PARAMS, "re-init with bad params", 0);
    expect(of_controller_update(&a, &m, OF_MODE_TRACKING, 0.01f, &o) == OF_ERR_NOT_INITIALISED,
           "a failed re-init leaves it uninitialised", 0);
    free(garbage);
    free(raw);
}

/* The free functions: every nasty value in every argument. */
static void free_functions(void) {
    for (size_t i = 0; i < N_NASTY; ++i) {
        for (size_t j = 0; j < N_NASTY; ++j) {
            float kp = 0, ki = 0;
            int32_t s = of_design_tracking_gains(NASTY[i], NASTY[j], 0.7f, &kp, &ki);
            expect(is_code(s) && (s != OF_OK || (isfinite(kp) && isfinite(ki) && kp > 0 && ki > 0)), "gains", (long)(i * 10 + j));
            const float a[4] = {1, NASTY[i], 0, 1}, b[2] = {NASTY[j], 0}, q[4] = {1, 0, 0, 0};
            OfVec3 w = {0, 0, 0}, omega = {NASTY[i], 0, NASTY[j]};
            s = of_flow_from_affine(&a, &b, 0.04f, omega, &q, 300.0f, &w);
            expect((s == OF_OK && finite3(w)) || s == OF_ERR_BAD_INPUT, "flow from affine", (long)(i * 10 + j));
        }
    }
}

int main(void) {
    expect(of_abi_version() == OF_ABI_VERSION, "ABI version", (long)of_abi_version());
    nulls();
    params();
    measurements();
    storage();
    free_functions();
    printf("hostile %s cases=%ld failures=%ld\n", failures ? "FAILED" : "ok", cases, failures);
    return failures ? 1 : 0;
}
