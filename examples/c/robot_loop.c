/*
 * examples/robot_loop.rs in C, through the C ABI (capi/include/iivs.h): the loop a user writes
 * for their own robot. Read q and qdot at 1 kHz and an image point at 30 Hz, call the
 * controller, send the torques. The library's plant (the URDF's dynamics with every link 20 %
 * heavier than the model) and an uncalibrated camera (rotation 0.5 rad, scale 0.5, unknown to
 * the controller) stand in for the robot and the camera.
 *
 *   robot_loop URDF LINK JOINT1 JOINT2 [--q0 Q1 Q2] [--radius R] [--seconds S]
 *
 * The start (--q0) and the ellipse's radius (--radius, task-plane metres before the camera's
 * scale 0.5) default to the ones examples/robot_loop.rs picks for the UR5 (tool0,
 * shoulder_lift_joint, elbow_joint): q0 = (0, 2.0158552860534504) rad, the ellipse's radius
 * 0.040350797389935640 in the image. Everything else is robot_loop.rs's: the implicit
 * sliding-mode law at 1 kHz, rho from bounds derived from the URDF, F-hat from the model,
 * Gamma = 0.25 r^2 I, lambda = 2/s, theta-hat(0) = -I.
 *
 * Prints one JSON line {"status": "tracked" | "not tracked" | "failed", "final_ec": ...,
 * "max_ec_last_quarter": ..., "radius": ..., "peak_tau": ...} (|e_c| in image units, the
 * largest |torque| of either joint in N m) and exits 0 only when tracked: the last quarter's
 * and the final |e_c| below a tenth of the radius (robot_loop.rs's test's criterion).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "iivs.h"

#define PERIOD 1e-3
#define FRAME_PERIOD (1.0 / 30.0)

/* The stand-in for the robot: the plant's task and state, and the camera. */
typedef struct World {
    IivsTask *plant;
    double q[2], qd[2];
} World;

static char message[1024];

static int failed(const char *what, const char *why) {
    printf("{\"status\": \"failed\", \"error\": \"%s: %s\"}\n", what, why);
    return 2;
}

/* The camera the controller does not know: y = 0.5 R(0.5) x. */
static void camera(const double x[2], double y[2]) {
    double c = 0.5 * cos(0.5), s = 0.5 * sin(0.5);
    y[0] = c * x[0] + s * x[1];
    y[1] = -s * x[0] + c * x[1];
}

static IivsStatus image(World *w, double y[2]) {
    double x[2];
    IivsStatus st = iivs_task_position(w->plant, w->q, 2, x);
    if (st == IIVS_STATUS_OK) camera(x, y);
    return st;
}

/* qdd at (q, qd) under tau. */
static IivsStatus accel(World *w, const double q[2], const double qd[2], const double tau[2],
                        double a[2]) {
    return iivs_task_forward_dynamics(w->plant, q, qd, tau, 2, a);
}

/* One period with the torque held (RK4, four substeps), as robot_loop.rs's World::step. */
static IivsStatus step(World *w, const double tau[2]) {
    const double h = PERIOD / 4.0;
    for (int k = 0; k < 4; k++) {
        double q[2], qd[2], a1[2], a2[2], a3[2], a4[2], v2[2], v3[2], v4[2], x[2], v[2];
        IivsStatus st;
        memcpy(q, w->q, sizeof q);
        memcpy(qd, w->qd, sizeof qd);
        if ((st = accel(w, q, qd, tau, a1))) return st;
        for (int i = 0; i < 2; i++) {
            x[i] = q[i] + qd[i] * (h / 2.0);
            v[i] = qd[i] + a1[i] * (h / 2.0);
            v2[i] = v[i];
        }
        if ((st = accel(w, x, v, tau, a2))) return st;
        for (int i = 0; i < 2; i++) {
            x[i] = q[i] + v2[i] * (h / 2.0);
            v[i] = qd[i] + a2[i] * (h / 2.0);
            v3[i] = v[i];
        }
        if ((st = accel(w, x, v, tau, a3))) return st;
        for (int i = 0; i < 2; i++) {
            x[i] = q[i] + v3[i] * h;
            v[i] = qd[i] + a3[i] * h;
            v4[i] = v[i];
        }
        if ((st = accel(w, x, v, tau, a4))) return st;
        for (int i = 0; i < 2; i++) {
            w->q[i] += (qd[i] + v2[i] * 2.0 + v3[i] * 2.0 + v4[i]) * (h / 6.0);
            w->qd[i] += (a1[i] + a2[i] * 2.0 + a3[i] * 2.0 + a4[i]) * (h / 6.0);
        }
    }
    return IIVS_STATUS_OK;
}

/* robot_loop.rs's gains: the implicit law at 1 kHz, rho derived from the URDF. */
static void gains(IivsCascadeGains *g, double radius) {
    iivs_cascade_gains_default(g);
    g->lambda = 2.0;
    g->gamma[0] = g->gamma[3] = 0.25 * radius * radius;
    g->gamma[1] = g->gamma[2] = 0.0;
    g->theta_hat0[0] = g->theta_hat0[3] = -1.0;
    g->theta_hat0[1] = g->theta_hat0[2] = 0.0;
    g->k_d[0] = g->k_d[1] = 5.0;
    g->epsilon = 1e-2;
    g->smoothing = IIVS_SMOOTHING_IMPLICIT;
    g->rho_form = IIVS_RHO_FORM_DERIVED;
    g->rho_fraction = 0.3;
    g->rho_k = 0.1;
    g->nominal = IIVS_NOMINAL_LAW_MODEL;
    g->period = PERIOD;
}

typedef struct Outcome {
    double final_ec, max_ec_last_quarter, peak_tau;
} Outcome;

/* The user's part: 1 kHz encoders, 30 Hz frames, one controller call per tick. */
static int control_loop(IivsController *ctrl, World *w, double seconds, Outcome *o) {
    long n = lround(seconds / PERIOD);
    double next_frame = 0.0;
    o->max_ec_last_quarter = 0.0;
    o->peak_tau = 0.0;
    for (long k = 0; k <= n; k++) {
        double t = (double)k * PERIOD, y[2], ystar[2];
        IivsFrame frame;
        IivsMeasurement m = {t, w->q, 2, w->qd, 2, NULL}; /* read the encoders */
        IivsCommand cmd;
        if (t >= next_frame - 1e-9) { /* a new camera frame */
            if (image(w, frame.y)) return failed("image", iivs_task_last_error(w->plant));
            frame.stamp = t;
            m.frame = &frame;
            next_frame += FRAME_PERIOD;
        }
        if (k == 0 && iivs_controller_reset(ctrl, &m))
            return failed("reset", iivs_controller_last_error(ctrl));
        if (iivs_controller_update(ctrl, &m, &cmd)) /* the controller's one call */
            return failed("update", iivs_controller_last_error(ctrl));
        if (image(w, y) || iivs_controller_desired(ctrl, ystar))
            return failed("error", iivs_task_last_error(w->plant));
        o->final_ec = hypot(y[0] - ystar[0], y[1] - ystar[1]);
        if (t >= 0.75 * seconds && o->final_ec > o->max_ec_last_quarter)
            o->max_ec_last_quarter = o->final_ec;
        o->peak_tau = fmax(o->peak_tau, fmax(fabs(cmd.value[0]), fabs(cmd.value[1])));
        if (step(w, cmd.value)) /* send the torques; the robot moves for one period */
            return failed("plant", iivs_task_last_error(w->plant));
    }
    return 0;
}

typedef struct Args {
    const char *urdf, *link, *active[2];
    double q0[2], radius, seconds;
} Args;

static int parse(int argc, char **argv, Args *a) {
    if (argc < 5) return 0;
    a->urdf = argv[1];
    a->link = argv[2];
    a->active[0] = argv[3];
    a->active[1] = argv[4];
    a->q0[0] = 0.0;
    a->q0[1] = 2.0158552860534504;
    a->radius = 0.04035079738993564;
    a->seconds = 30.0;
    for (int i = 5; i < argc; i++) {
        if (!strcmp(argv[i], "--q0") && i + 2 < argc) {
            a->q0[0] = atof(argv[++i]);
            a->q0[1] = atof(argv[++i]);
        } else if (!strcmp(argv[i], "--radius") && i + 1 < argc) {
            a->radius = atof(argv[++i]);
        } else if (!strcmp(argv[i], "--seconds") && i + 1 < argc) {
            a->seconds = atof(argv[++i]);
        } else {
            return 0;
        }
    }
    return a->radius > 0.0 && a->seconds > 0.0;
}

/* The model, the nominal and plant tasks (plane origin at the start point). */
static int setup(const Args *a, IivsTask **nominal, IivsTask **plant) {
    IivsModel *model = NULL, *heavier = NULL;
    IivsTaskSpec spec = {a->link, {a->active[0], a->active[1]}, NULL, NULL, 0};
    if (iivs_model_from_urdf_file(a->urdf, &model, message, sizeof message))
        return failed("model", message);
    if (iivs_model_scaled(model, 1.2, &heavier, message, sizeof message))
        return failed("plant model", message);
    if (iivs_task_new(model, &spec, nominal, message, sizeof message) ||
        iivs_task_new(heavier, &spec, plant, message, sizeof message))
        return failed("task", message);
    iivs_model_free(model);
    iivs_model_free(heavier);
    if (iivs_task_set_origin_at(*nominal, a->q0, 2))
        return failed("origin", iivs_task_last_error(*nominal));
    if (iivs_task_set_origin_at(*plant, a->q0, 2))
        return failed("origin", iivs_task_last_error(*plant));
    return 0;
}

int main(int argc, char **argv) {
    Args a;
    IivsTask *nominal = NULL;
    IivsController *ctrl = NULL;
    IivsCascadeGains g;
    World w = {NULL, {0, 0}, {0, 0}};
    Outcome o = {NAN, NAN, NAN};
    double first[2];
    int rc;
    if (!parse(argc, argv, &a)) {
        fprintf(stderr, "usage: robot_loop URDF LINK JOINT1 JOINT2 [--q0 Q1 Q2] [--radius R] "
                        "[--seconds S]\n");
        return 2;
    }
    if ((rc = setup(&a, &nominal, &w.plant))) return rc;
    memcpy(w.q, a.q0, sizeof w.q);
    /* The user's desired curve, drawn in the image around the first frame's point. */
    if (image(&w, first)) return failed("image", iivs_task_last_error(w.plant));
    IivsEllipse desired = {{first[0], first[1]}, {a.radius, 0.75 * a.radius}, 0.5, 0.0};
    gains(&g, a.radius);
    if (iivs_controller_new_cascade(nominal, &g, &desired, &ctrl, message, sizeof message))
        return failed("controller", message);
    iivs_task_free(nominal);
    if ((rc = control_loop(ctrl, &w, a.seconds, &o))) return rc;
    int tracked = o.max_ec_last_quarter < 0.1 * a.radius && o.final_ec < 0.1 * a.radius;
    printf("{\"status\": \"%s\", \"final_ec\": %.9e, \"max_ec_last_quarter\": %.9e, "
           "\"radius\": %.9e, \"peak_tau\": %.4g}\n",
           tracked ? "tracked" : "not tracked", o.final_ec, o.max_ec_last_quarter, a.radius,
           o.peak_tau);
    iivs_controller_free(ctrl);
    iivs_task_free(w.plant);
    return tracked ? 0 : 1;
}
