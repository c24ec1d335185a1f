/* A point-mass landing flown through ofcore's C ABI: the paper's tracking scenario
 * (xi(0) = [20; 20; -20], v(0) = 0) and its obstacle scenario ([3; 3; -2.5], k_o = 21,
 * alpha = 0.5 / d_o(0)). Ideal measurements, force applied directly, exact integration over
 * 2 ms steps. The controller runs on a thread whose stack is painted first, so that the
 * program can report the stack the controller used.
 *
 * Prints one line per scenario and exits 0 when both land under 0.5 m/s (and the obstacle
 * scenario enters the influence sphere once and leaves it once), and when an affine flow sample
 * with its frames' IMU is derotated with that IMU (it needs no rates of this step) and one whose
 * frame quaternion is not a rotation is refused.
 *
 * Build: cc -std=c99 -O2 -Iinclude c/point_mass_landing.c libofcore.a -lpthread -o landing */
#define _POSIX_C_SOURCE 200809L
#include "ofcore.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define STACK_BYTES (256 * 1024)
#define PAINT 0xA5

typedef struct {
    int with_obstacle;
    int landed;
    float impact_speed_m_s, landing_error_m, t_s, min_clearance_m;
    int entries, exits;
} Run;

static float norm3(const float v[3]) { return sqrtf(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]); }

static void *fly(void *arg) {
    Run *run = (Run *)arg;
    const float obstacle[3] = {3.0f, 3.0f, -2.5f};
    float xi[3] = {20.0f, 20.0f, -20.0f}, v[3] = {0.0f, 0.0f, 0.0f};
    const float dt = 0.002f, skid = 0.2f;
    OfParams params;
    OfController ctrl;
    OfMeasurements m;
    OfOutput out;
    int inside = 0;
    run->min_clearance_m = 1e9f;
    of_params_paper(&params);
    if (run->with_obstacle) {
        float d0[3] = {obstacle[0] - xi[0], obstacle[1] - xi[1], obstacle[2] - xi[2]};
        params.obstacles[0].enabled = 1;
        params.obstacles[0].alpha = 0.5f / norm3(d0);
        params.obstacles[0].k_o_m_s2 = 21.0f;
    }
    if (of_controller_init(&ctrl, &params) != OF_OK) {
        fprintf(stderr, "init failed\n");
        return NULL;
    }
    for (int k = 0; k < 60000; ++k) {
        float h = -xi[2];
        of_measurements_none(&m);
        m.has_attitude = 1; /* level: q = identity */
        m.has_rates = 1;
        m.flow_kind = OF_FLOW_KIND_NED;
        m.flow_quality = 255;
        m.w_ned_1_s = (OfVec3){-v[0] / h, -v[1] / h, -v[2] / h};
        m.has_target = 1;
        m.target_bearing_body = (OfVec3){-xi[0], -xi[1], -xi[2]};
        if (run->with_obstacle) {
            float p[3] = {obstacle[0] - xi[0], obstacle[1] - xi[1], obstacle[2] - xi[2]};
            float d = norm3(p);
            m.obstacles[0].valid = 1;
            m.obstacles[0].bearing_body = (OfVec3){p[0], p[1], p[2]};
            m.obstacles[0].w_ned_1_s = (OfVec3){-v[0] / d, -v[1] / d, -v[2] / d};
            if (d < run->min_clearance_m) run->min_clearance_m = d;
            if (d <= 0.5f && !inside) run->entries++;
            if (d > 0.5f && inside) run->exits++;
            inside = d <= 0.5f;
        }
        uint8_t mode = run->with_obstacle ? OF_MODE_TRACKING_WITH_AVOIDANCE : OF_MODE_TRACKING;
        if (of_controller_update(&ctrl, &m, mode, dt, &out) != OF_OK) {
            fprintf(stderr, "update failed\n");
            return NULL;
        }
        float a[3] = {out.force_limited_ned_n.x / params.mass_kg, out.force_limited_ned_n.y / params.mass_kg,
                      out.force_limited_ned_n.z / params.mass_kg + params.gravity_m_s2};
        float xn[3], vn[3];
        for (int i = 0; i < 3; ++i) {
            xn[i] = xi[i] + v[i] * dt + 0.5f * a[i] * dt * dt;
            vn[i] = v[i] + a[i] * dt;
        }
        if (-xn[2] <= skid) {
            float frac = (-xi[2] - skid) / (xn[2] - xi[2]);
            float vt[3], xt[3];
            for (int i = 0; i < 3; ++i) {
                vt[i] = v[i] + a[i] * dt * frac;
                xt[i] = xi[i] + v[i] * dt * frac + 0.5f * a[i] * dt * frac * dt * frac;
            }
            run->landed = 1;
            run->impact_speed_m_s = norm3(vt);
            run->landing_error_m = sqrtf(xt[0] * xt[0] + xt[1] * xt[1]);
            run->t_s = (k + frac) * dt;
            return NULL;
        }
        memcpy(xi, xn, sizeof xi);
        memcpy(v, vn, sizeof v);
    }
    return NULL;
}

/* One step with an affine sample of a still camera (A = I, b = 0): fresh flow (status 0) with the
 * frames' IMU even without this step's rates; no flow without either; refused (counted in
 * `rejected`) when the frame quaternion is all zeros. Returns 1 when all three hold. */
static int frame_imu_check(void) {
    OfParams params;
    OfController ctrl;
    OfMeasurements m;
    OfOutput out;
    int ok = 1;
    of_params_paper(&params);
    for (int c = 0; c < 3; ++c) {
        if (of_controller_init(&ctrl, &params) != OF_OK) return 0;
        of_measurements_none(&m);
        m.has_attitude = 1;
        m.has_rates = 0;
        m.flow_kind = OF_FLOW_KIND_AFFINE;
        m.affine_a[0] = 1.0f;
        m.affine_a[3] = 1.0f;
        m.frame_dt_s = 0.04f;
        m.flow_quality = 200;
        m.has_target = 1;
        m.target_bearing_body = (OfVec3){0.0f, 0.0f, 1.0f};
        m.has_frame_imu = c != 1;
        m.frame_q_body_to_ned_wxyz[0] = c == 2 ? 0.0f : 1.0f;
        if (of_controller_update(&ctrl, &m, OF_MODE_TRACKING, 0.01f, &out) != OF_OK) return 0;
        if (c == 0) ok = ok && out.flow_status == 0 && out.rejected == 0 && norm3((float[3]){out.w_ned_1_s.x, out.w_ned_1_s.y, out.w_ned_1_s.z}) < 1e-6f;
        if (c == 1) ok = ok && out.flow_status != 0;
        if (c == 2) ok = ok && out.flow_status != 0 && out.rejected >= 1 && isfinite(out.thrust_n);
    }
    return ok;
}

/* Run `fly` on a painted stack; return the bytes of stack it touched. */
static size_t fly_on_painted_stack(Run *run) {
    unsigned char *stack = malloc(STACK_BYTES);
    pthread_attr_t attr;
    pthread_t thread;
    size_t used;
    if (!stack) return 0;
    memset(stack, PAINT, STACK_BYTES);
    pthread_attr_init(&attr);
    pthread_attr_setstack(&attr, stack, STACK_BYTES);
    pthread_create(&thread, &attr, fly, run);
    pthread_join(thread, NULL);
    used = STACK_BYTES;
    for (size_t i = 0; i < STACK_BYTES && stack[i] == PAINT; ++i) used--;
    free(stack);
    return used;
}

int main(void) {
    int ok = 1;
    for (int with_obstacle = 0; with_obstacle <= 1; ++with_obstacle) {
        Run run = {0};
        run.with_obstacle = with_obstacle;
        size_t stack = fly_on_painted_stack(&run);
        printf("%s landed=%d impact_m_s=%.4f error_m=%.4f t_s=%.2f", with_obstacle ? "avoidance" : "tracking",
               run.landed, run.impact_speed_m_s, run.landing_error_m, run.t_s);
        if (with_obstacle)
            printf(" min_clearance_m=%.4f entries=%d exits=%d", run.min_clearance_m, run.entries, run.exits);
        printf(" thread_stack_bytes=%zu controller_bytes=%zu\n", stack, sizeof(OfController));
        ok = ok && run.landed && run.impact_speed_m_s < 0.5f;
        if (with_obstacle) ok = ok && run.entries == 1 && run.exits == 1;
    }
    int frame_imu = frame_imu_check();
    printf("frame_imu ok=%d\n", frame_imu);
    return ok && frame_imu ? 0 : 1;
}
