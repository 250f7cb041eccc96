/*
 * MujocoPlant: the skid-steered robot in MuJoCo (docs/plants.md, "A physics-engine plant").
 *
 * The MJCF is written here from the parameters (write_mjcf: the one place it is made; the build
 * stores the defaults' as resources/robot.xml through fuzzyslip_mujoco_mjcf): a chassis on a free
 * joint with the platform's and belts' mass at the centre of mass height, four wheels on hinges
 * (spheres of the wheel radius touching the ground plane: point contacts, as plant.md's model),
 * each side's two wheels tied by a joint equality (the belt) and the belt's spin inertia as the
 * hinges' armature. Drive torques, rolling resistance r f_r N_i tanh(Omega_i / omega_eps) and the
 * bearing torque act on the hinges as applied forces, with N_i MuJoCo's normal force of the last
 * substep. A communication step is taken in n = ceil(h / timestep) equal MuJoCo steps.
 *
 * libmujoco is opened at instantiation from the folder of this library (dladdr / GetModuleHandleEx)
 * and called through a table of function pointers: nothing is linked at build time, nothing is
 * searched for. The mjModel is compiled when the parameters are applied and again only when a fixed
 * one changed; the state is MuJoCo's integration state copied into the values after every step
 * (mujoco_plant.h), so FMU states, serialization and reset are the skeleton's.
 */
#if !defined(_WIN32)
#define _GNU_SOURCE /* dladdr */
#endif
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#if defined(_WIN32)
#include <windows.h>
#define EXPORT __declspec(dllexport)
#else
#include <dlfcn.h>
#define EXPORT __attribute__((visibility("default")))
#endif
#include <mujoco/mujoco.h>

#include "component.h"

#define I(name) (c->v.integer[VR_##name])
#define TWO_PI 6.283185307179586

/* the MuJoCo functions used, called through the table `Mujoco` (opened at instantiation) */
#define MUJOCO_FUNCTIONS(X)                                                                                  \
    X(mj_parseXMLString) X(mj_compile) X(mjs_getError) X(mj_deleteSpec) X(mj_makeData) X(mj_deleteData)      \
    X(mj_deleteModel) X(mj_step) X(mj_forward) X(mj_stateSize) X(mj_getState) X(mj_setState) \
    X(mj_name2id) X(mj_contactForce) X(mj_version)

typedef struct {
#define FUNCTION_FIELD(name) __typeof__(&name) name;
    MUJOCO_FUNCTIONS(FUNCTION_FIELD)
} Mujoco;

typedef struct {
    void *library;
    Mujoco mj;
    mjModel *m;
    mjData *d;
    double settled[MJ_STATE_MAX]; /* the integration state after settling at rest */
    /* the fixed parameters the model was compiled from */
    double built_real[NVARS];
    int built_integer[NVARS];
    char built_string[NVARS][STRING_SIZE];
    int wheel_geom[4], wheel_dof[4], wheel_qpos[4], ground;
} Engine;

static const double WX_SIGN[4] = {1, 1, -1, -1}; /* 1 FL, 2 FR, 3 RL, 4 RR (plant.md section 1) */
static const double WY_SIGN[4] = {1, -1, 1, -1};
static const char *const WARNINGS[mjNWARNING] = {
    "near singular inertia", "contact list full", "constraint list full", "bad number in qpos",
    "bad number in qvel",    "bad number in qacc", "bad number in ctrl"};

/* ------------------------------------------------------------ loading MuJoCo */
EXPORT int fuzzyslip_mujoco_mjcf(const void *instance, char *buffer, int size);
static void free_engine(Engine *e);

/* The folder of this library, with its separator, into `folder`; 0 if it cannot be found. */
static int own_folder(char *folder, size_t size) {
#if defined(_WIN32)
    HMODULE self = NULL;
    if (!GetModuleHandleExA(GET_MODULE_HANDLE_EX_FLAG_FROM_ADDRESS | GET_MODULE_HANDLE_EX_FLAG_UNCHANGED_REFCOUNT,
                            (LPCSTR)(void *)&fuzzyslip_mujoco_mjcf, &self))
        return 0;
    DWORD n = GetModuleFileNameA(self, folder, (DWORD)size);
    if (n == 0 || n >= size) return 0;
#else
    Dl_info info;
    if (!dladdr((void *)&fuzzyslip_mujoco_mjcf, &info) || info.dli_fname == NULL) return 0;
    if (snprintf(folder, size, "%s", info.dli_fname) >= (int)size) return 0;
#endif
    char *slash = strrchr(folder, '/');
#if defined(_WIN32)
    char *backslash = strrchr(folder, '\\');
    if (backslash && (!slash || backslash > slash)) slash = backslash;
#endif
    if (slash == NULL) return 0;
    slash[1] = '\0';
    return 1;
}

int model_instantiate(Instance *c) {
    char path[4096];
    if (!own_folder(path, sizeof path - sizeof MUJOCO_LIBRARY)) {
        log_error(c, "%s: the folder of its own library could not be found (to open " MUJOCO_LIBRARY ")",
                  MODEL_IDENTIFIER);
        return 0;
    }
    strcat(path, MUJOCO_LIBRARY);
    Engine *e = calloc(1, sizeof *e);
    if (e == NULL) return 0;
#if defined(_WIN32) /* MuJoCo's own dependencies are looked for beside it first */
    e->library = (void *)LoadLibraryExA(path, NULL, LOAD_WITH_ALTERED_SEARCH_PATH);
#define SYMBOL(name) (void *)GetProcAddress((HMODULE)e->library, #name)
#else
    e->library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
#define SYMBOL(name) dlsym(e->library, #name)
#endif
    if (e->library == NULL) {
        log_error(c, "%s: MuJoCo could not be opened from %s", MODEL_IDENTIFIER, path);
        free(e);
        return 0;
    }
#define LOAD_FUNCTION(name)                                                                  \
    *(void **)&e->mj.name = SYMBOL(name);                                                    \
    if (e->mj.name == NULL) {                                                                \
        log_error(c, "%s: %s has no function " #name " (another MuJoCo version than the build's?)", \
                  MODEL_IDENTIFIER, path);                                                   \
        free_engine(e);                                                                      \
        return 0;                                                                            \
    }
    MUJOCO_FUNCTIONS(LOAD_FUNCTION)
    if (e->mj.mj_version() != mjVERSION_HEADER) { /* the structs this file reads are the build's */
        log_error(c, "%s: %s is MuJoCo %d, the FMU was built for %d", MODEL_IDENTIFIER, path, e->mj.mj_version(),
                  mjVERSION_HEADER);
        free_engine(e);
        return 0;
    }
    c->engine = e;
    return 1;
}

static void release_model(Engine *e) {
    if (e->d) e->mj.mj_deleteData(e->d);
    if (e->m) e->mj.mj_deleteModel(e->m);
    e->d = NULL;
    e->m = NULL;
}

/* The library stays loaded until the process ends: MuJoCo's C++ statics (its plugin and resource
 * registries, made when it is loaded) are not made to be unloaded and loaded again. */
static void free_engine(Engine *e) {
    release_model(e);
    free(e);
}

void model_free(Instance *c) {
    if (c->engine) free_engine(c->engine);
    c->engine = NULL;
}

/* ------------------------------------------------------------------ the MJCF */
/* The robot's geometry and inertias from the parameters (plant.md section 3's meanings). */
typedef struct {
    double L, W, r, ww, h, m_chassis, m_wheel, i_chassis[3], i_wheel[3], armature, mu;
} Robot;

static int derive(const double *p, Robot *b, char *why, size_t n) {
    b->L = p[VR_wheelbase];
    b->W = p[VR_track_width];
    b->r = p[VR_wheel_radius];
    b->ww = p[VR_wheel_width];
    b->h = p[VR_cog_height];
    b->m_wheel = p[VR_mass_wheel];
    b->m_chassis = p[VR_mass_platform] + 2 * p[VR_mass_belt]; /* the belts move with the chassis */
    b->mu = p[VR_peak_adhesion];
    double spin = b->m_wheel * b->r * b->r / 2; /* a wheel as a disc */
    double across = b->m_wheel * (3 * b->r * b->r + b->ww * b->ww) / 12;
    b->i_wheel[0] = across;
    b->i_wheel[1] = spin;
    b->i_wheel[2] = across;
    /* a side's spin inertia (0: (m_w + m_b) r^2, plant.md) less its two wheels': the belt, as armature */
    double side = p[VR_spin_inertia] > 0 ? p[VR_spin_inertia] : (b->m_wheel + p[VR_mass_belt]) * b->r * b->r;
    b->armature = side / 2 - spin;
    if (b->armature < 0) {
        snprintf(why, n, "parameter 'spin_inertia' = %g is invalid: a side's two wheels alone have %g kg.m2", side,
                 2 * spin);
        return 0;
    }
    /* the yaw inertia about R is the whole robot's: the chassis gets what the wheels leave */
    double arm2 = b->L * b->L / 4 + b->W * b->W / 4;
    double izz = p[VR_yaw_inertia] - 4 * (across + b->m_wheel * arm2);
    if (!(izz > 0)) {
        snprintf(why, n, "parameter 'yaw_inertia' = %g is invalid: the four wheels alone have %g kg.m2 about R",
                 p[VR_yaw_inertia], 4 * (across + b->m_wheel * arm2));
        return 0;
    }
    /* roll and pitch: a box of this yaw inertia and height 2 h (they act through load transfer only) */
    double s = b->L * b->L + b->W * b->W, hh = 4 * b->h * b->h;
    b->i_chassis[0] = izz * (b->W * b->W + hh) / s;
    b->i_chassis[1] = izz * (b->L * b->L + hh) / s;
    b->i_chassis[2] = izz;
    return 1;
}

/* The MJCF of the parameters `p` (reals), `n` (integers) and `s` (strings); the characters
 * written (>= size: truncated), or -1 with `why` set when the parameters make no robot. */
static int write_mjcf(const double *p, const int *n, const char *const *s, char *buffer, int size, char *why,
                      size_t why_size) {
    Robot b;
    if (!derive(p, &b, why, why_size)) return -1;
    const double tc = p[VR_contact_time_constant], dr = p[VR_contact_damping_ratio];
    /* MuJoCo's keywords for the integrators this FMU names in lower case */
    const char *integrator = strcmp(s[VR_integrator], "euler") == 0 ? "Euler"
                             : strcmp(s[VR_integrator], "rk4") == 0 ? "RK4"
                                                                    : s[VR_integrator];
    int k = snprintf(
        buffer, size,
        "<mujoco model=\"fuzzyslip_robot\">\n"
        "  <!-- written by MujocoPlant from its parameters (docs/plants.md, A physics-engine plant) -->\n"
        "  <compiler angle=\"radian\" autolimits=\"true\"/>\n"
        "  <option timestep=\"%.15g\" gravity=\"0 0 %.15g\" integrator=\"%s\" cone=\"%s\" iterations=\"%d\" "
        "tolerance=\"%.15g\"/>\n"
        "  <default>\n"
        "    <geom condim=\"3\" friction=\"%.15g 0.005 0.0001\" solref=\"%.15g %.15g\"/>\n"
        "    <equality solref=\"%.15g %.15g\"/>\n"
        "  </default>\n"
        "  <worldbody>\n"
        "    <light pos=\"0 0 4\" dir=\"0 0 -1\" directional=\"true\"/>\n"
        "    <geom name=\"ground\" type=\"plane\" size=\"0 0 0.1\" rgba=\"0.75 0.75 0.7 1\"/>\n"
        "    <body name=\"chassis\" pos=\"%.15g %.15g %.15g\" euler=\"0 0 %.15g\">\n"
        "      <freejoint name=\"chassis\"/>\n"
        "      <inertial pos=\"0 0 %.15g\" mass=\"%.15g\" diaginertia=\"%.15g %.15g %.15g\"/>\n"
        "      <geom name=\"platform\" type=\"box\" size=\"%.15g %.15g %.15g\" pos=\"0 0 %.15g\" contype=\"0\" "
        "conaffinity=\"0\" rgba=\"0.15 0.35 0.75 1\"/>\n",
        p[VR_timestep], -p[VR_gravity], integrator, s[VR_cone], n[VR_solver_iterations],
        p[VR_solver_tolerance], b.mu, tc, dr, tc, dr, p[VR_x0], p[VR_y0], b.r, p[VR_phi0], b.h - b.r, b.m_chassis,
        b.i_chassis[0], b.i_chassis[1], b.i_chassis[2], b.L / 2, b.W / 2 - b.ww, fmin(b.r / 3, 0.05), b.h - b.r);
    for (int i = 0; i < 4; i++)
        k += snprintf(
            buffer + (k < size ? k : size), k < size ? size - k : 0,
            "      <body name=\"wheel_%d\" pos=\"%.15g %.15g 0\">\n"
            "        <joint name=\"wheel_%d\" type=\"hinge\" axis=\"0 1 0\" armature=\"%.15g\"/>\n"
            "        <inertial pos=\"0 0 0\" mass=\"%.15g\" diaginertia=\"%.15g %.15g %.15g\"/>\n"
            "        <geom name=\"wheel_%d\" type=\"sphere\" size=\"%.15g\" group=\"3\"/>\n"
            "        <geom name=\"tyre_%d\" type=\"cylinder\" size=\"%.15g %.15g\" euler=\"1.5707963267948966 0 0\" "
            "contype=\"0\" conaffinity=\"0\" rgba=\"0.1 0.1 0.1 1\"/>\n"
            "      </body>\n",
            i + 1, WX_SIGN[i] * b.L / 2, WY_SIGN[i] * b.W / 2, i + 1, b.armature, b.m_wheel, b.i_wheel[0],
            b.i_wheel[1], b.i_wheel[2], i + 1, b.r, i + 1, b.r, b.ww / 2);
    k += snprintf(buffer + (k < size ? k : size), k < size ? size - k : 0,
                  "    </body>\n"
                  "  </worldbody>\n"
                  "  <equality>\n"
                  "    <joint name=\"belt_left\" joint1=\"wheel_1\" joint2=\"wheel_3\" polycoef=\"0 1 0 0 0\"/>\n"
                  "    <joint name=\"belt_right\" joint1=\"wheel_2\" joint2=\"wheel_4\" polycoef=\"0 1 0 0 0\"/>\n"
                  "  </equality>\n"
                  "</mujoco>\n");
    return k;
}

static void strings_of(const Instance *c, const char *s[NVARS]) {
    for (int i = 0; i < NVARS; i++) s[i] = c ? c->v.string[i] : START_STRING[i];
}

EXPORT int fuzzyslip_mujoco_mjcf(const void *instance, char *buffer, int size) {
    const Instance *c = instance;
    const char *s[NVARS];
    char why[256];
    strings_of(c, s);
    return write_mjcf(c ? c->v.real : START_REAL, c ? c->v.integer : START_INT, s, buffer, size, why, sizeof why);
}

/* ------------------------------------------------------- building the model */
static int fixed(int vr) { return IS_PARAMETER[vr] && !IS_TUNABLE[vr]; }

static int needs_build(const Instance *c, const Engine *e) {
    if (e->m == NULL) return 1;
    for (int i = 0; i < NVARS; i++)
        if (fixed(i) && (c->v.real[i] != e->built_real[i] || c->v.integer[i] != e->built_integer[i] ||
                         strcmp(c->v.string[i], e->built_string[i]) != 0))
            return 1;
    return 0;
}

static int mujoco_warning(Instance *c, Engine *e, const char *when) {
    for (int w = 0; w < mjNWARNING; w++)
        if (e->d->warning[w].number > 0) {
            log_error(c, "%s: MuJoCo failed %s (%s, at dof or index %d): reduce 'timestep' or soften the contacts "
                      "('contact_time_constant')", MODEL_IDENTIFIER, when, WARNINGS[w], e->d->warning[w].lastinfo);
            return 1;
        }
    return 0;
}

/* Each wheel's contact force on it from the ground: normal (world z), longitudinal and lateral in
 * the heading frame of `phi` (the contacts of the last substep). */
static void wheel_forces(const Engine *e, double phi, double normal[4], double longitudinal[4], double lateral[4]) {
    const mjModel *m = e->m;
    const mjData *d = e->d;
    double cs = cos(phi), sn = sin(phi);
    for (int i = 0; i < 4; i++) normal[i] = longitudinal[i] = lateral[i] = 0;
    for (int k = 0; k < d->ncon; k++) {
        const mjContact *con = d->contact + k;
        if (con->efc_address < 0) continue;
        for (int i = 0; i < 4; i++) {
            /* the force is geom[0]'s on geom[1] along the frame, whose normal points from geom[0] to geom[1] */
            double sign = con->geom[1] == e->wheel_geom[i] ? 1 : con->geom[0] == e->wheel_geom[i] ? -1 : 0;
            if (sign == 0) continue;
            double f[6], world[3];
            e->mj.mj_contactForce(m, d, k, f);
            for (int a = 0; a < 3; a++)
                world[a] = sign * (f[0] * con->frame[a] + f[1] * con->frame[3 + a] + f[2] * con->frame[6 + a]);
            normal[i] += world[2];
            longitudinal[i] += cs * world[0] + sn * world[1];
            lateral[i] += -sn * world[0] + cs * world[1];
        }
    }
}

static void yaw_roll_pitch(const double *q, double *yaw, double *roll, double *pitch) {
    double w = q[0], x = q[1], y = q[2], z = q[3];
    *yaw = atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z));
    *roll = atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y));
    double sp = 2 * (w * y - z * x);
    *pitch = asin(sp > 1 ? 1 : sp < -1 ? -1 : sp);
}

static int build(Instance *c, Engine *e) {
    char mjcf[1 << 14], why[512] = "";
    const char *s[NVARS];
    strings_of(c, s);
    int k = write_mjcf(c->v.real, c->v.integer, s, mjcf, sizeof mjcf, why, sizeof why);
    if (k < 0) {
        log_error(c, "%s", why);
        return 0;
    }
    if (k >= (int)sizeof mjcf) {
        log_error(c, "%s: the robot's MJCF does not fit its buffer (%d characters)", MODEL_IDENTIFIER, k);
        return 0;
    }
    release_model(e);
    mjSpec *spec = e->mj.mj_parseXMLString(mjcf, NULL, why, sizeof why);
    if (spec == NULL) {
        log_error(c, "%s: MuJoCo could not read the robot's MJCF: %s", MODEL_IDENTIFIER, why);
        return 0;
    }
    e->m = e->mj.mj_compile(spec, NULL);
    if (e->m == NULL) snprintf(why, sizeof why, "%s", e->mj.mjs_getError(spec));
    e->mj.mj_deleteSpec(spec);
    if (e->m == NULL) {
        log_error(c, "%s: MuJoCo could not compile the robot's MJCF: %s", MODEL_IDENTIFIER, why);
        return 0;
    }
    e->d = e->mj.mj_makeData(e->m);
    int size = e->mj.mj_stateSize(e->m, mjSTATE_INTEGRATION);
    if (e->d == NULL || size > MJ_STATE_MAX) {
        log_error(c, "%s: MuJoCo's data could not be made (state of %d numbers, room for %d)", MODEL_IDENTIFIER, size,
                  MJ_STATE_MAX);
        release_model(e);
        return 0;
    }
    char name[16];
    for (int i = 0; i < 4; i++) {
        snprintf(name, sizeof name, "wheel_%d", i + 1);
        e->wheel_geom[i] = e->mj.mj_name2id(e->m, mjOBJ_GEOM, name);
        int joint = e->mj.mj_name2id(e->m, mjOBJ_JOINT, name);
        e->wheel_dof[i] = e->m->jnt_dofadr[joint];
        e->wheel_qpos[i] = e->m->jnt_qposadr[joint];
    }
    /* settle at rest on the contacts, then zero the velocities and put the pose back exactly */
    int steps = (int)ceil(R(settle_time) / R(timestep) - 1e-9);
    for (int i = 0; i < steps; i++) e->mj.mj_step(e->m, e->d);
    if (mujoco_warning(c, e, "while the robot settled at rest")) {
        release_model(e);
        return 0;
    }
    mjData *d = e->d;
    d->qpos[0] = R(x0);
    d->qpos[1] = R(y0);
    d->qpos[3] = cos(R(phi0) / 2);
    d->qpos[4] = d->qpos[5] = 0;
    d->qpos[6] = sin(R(phi0) / 2);
    for (int i = 0; i < 4; i++) d->qpos[e->wheel_qpos[i]] = 0;
    for (int i = 0; i < e->m->nv; i++) d->qvel[i] = 0;
    d->time = 0;
    e->mj.mj_forward(e->m, d);
    e->mj.mj_getState(e->m, d, e->settled, mjSTATE_INTEGRATION);
    for (int i = 0; i < NVARS; i++) {
        e->built_real[i] = c->v.real[i];
        e->built_integer[i] = c->v.integer[i];
        snprintf(e->built_string[i], STRING_SIZE, "%s", c->v.string[i]);
    }
    return 1;
}

/* The compiled model for the values' fixed parameters, with the tunable ones applied. */
static int prepare(Instance *c) {
    Engine *e = c->engine;
    if (needs_build(c, e) && !build(c, e)) return 0;
    for (int g = 0; g < e->m->ngeom; g++) e->m->geom_friction[3 * g] = R(peak_adhesion);
    return 1;
}

/* --------------------------------------------------------------- parameters */
static int one_of(Instance *c, int vr, const char *const *names, int n, const char *rule) {
    for (int i = 0; i < n; i++)
        if (strcmp(c->v.string[vr], names[i]) == 0) return 1;
    return invalid_string(c, vr, rule);
}

int model_configure(Instance *c) {
    static const char *const measurements[] = {"odometry", "body"}, *const cones[] = {"elliptic", "pyramidal"},
                             *const integrators[] = {"implicitfast", "implicit", "euler", "rk4"};
    const int positive[] = {VR_wheelbase, VR_track_width, VR_wheel_radius, VR_mass_platform, VR_mass_wheel,
                            VR_yaw_inertia, VR_slip_velocity_floor, VR_wheel_width, VR_timestep,
                            VR_contact_time_constant, VR_contact_damping_ratio};
    for (size_t i = 0; i < sizeof positive / sizeof *positive; i++)
        if (!(c->v.real[positive[i]] > 0)) return invalid_real(c, positive[i], "must be > 0");
    if (!one_of(c, VR_measurement, measurements, 2, "must be one of odometry, body") ||
        !one_of(c, VR_cone, cones, 2, "must be one of elliptic, pyramidal") ||
        !one_of(c, VR_integrator, integrators, 4, "must be one of implicitfast, implicit, euler, rk4"))
        return 0;
    if (I(solver_iterations) < 1) {
        log_error(c, "parameter 'solver_iterations' = %d is invalid: must be >= 1", I(solver_iterations));
        return 0;
    }
    return prepare(c);
}

/* ------------------------------------------------------------------- outputs */
static void outputs(Instance *c) {
    Engine *e = c->engine;
    const mjData *d = e->d;
    ModelState *st = &c->v.state;
    const double *q = d->qpos + 3, r = R(wheel_radius), w = R(track_width);
    double yaw, roll, pitch;
    yaw_roll_pitch(q, &yaw, &roll, &pitch);
    st->phi += remainder(yaw - st->phi, TWO_PI); /* continuous: the turn nearest the last heading */
    double phi = st->phi, cs = cos(phi), sn = sin(phi);
    /* the free joint: linear velocity and acceleration in the world, angular velocity in the body */
    const double *vw = d->qvel, *wl = d->qvel + 3, *aw = d->qacc;
    double omega = 2 * (q[1] * q[3] - q[0] * q[2]) * wl[0] + 2 * (q[2] * q[3] + q[0] * q[1]) * wl[1] +
                   (1 - 2 * (q[1] * q[1] + q[2] * q[2])) * wl[2];
    double vx = cs * vw[0] + sn * vw[1], vy = -sn * vw[0] + cs * vw[1];
    R(x) = d->qpos[0];
    R(y) = d->qpos[1];
    R(z) = d->qpos[2];
    R(phi) = phi;
    R(roll) = roll;
    R(pitch) = pitch;
    R(v_x) = vx;
    R(v_y) = vy;
    R(omega) = omega;
    R(a_x) = cs * aw[0] + sn * aw[1];
    R(a_y) = -sn * aw[0] + cs * aw[1];
    double spin[4], normal[4], longitudinal[4], lateral[4];
    wheel_forces(e, phi, normal, longitudinal, lateral);
    for (int i = 0; i < 4; i++) {
        spin[i] = d->qvel[e->wheel_dof[i]];
        /* plant.md section 4's slips, at the wheel's own spin and its nominal contact point */
        double u = r * spin[i], vxi = vx - omega * WY_SIGN[i] * w / 2, vyi = vy + omega * WX_SIGN[i] * R(wheelbase) / 2;
        double speed = fmax(fmax(fabs(u), hypot(vxi, vyi)), R(slip_velocity_floor));
        c->v.real[VR_omega_wheel_1 + 7 * i] = spin[i];
        c->v.real[VR_theta_wheel_1 + 7 * i] = d->qpos[e->wheel_qpos[i]];
        c->v.real[VR_slip_long_1 + 7 * i] = (u - vxi) / speed;
        c->v.real[VR_slip_lat_1 + 7 * i] = -vyi / speed;
        c->v.real[VR_normal_force_1 + 7 * i] = normal[i];
        c->v.real[VR_force_long_1 + 7 * i] = longitudinal[i];
        c->v.real[VR_force_lat_1 + 7 * i] = lateral[i];
        st->normal[i] = normal[i];
    }
    double left = (spin[0] + spin[2]) / 2, right = (spin[1] + spin[3]) / 2;
    R(omega_wheel_left) = left;
    R(omega_wheel_right) = right;
    R(theta_left) = (d->qpos[e->wheel_qpos[0]] + d->qpos[e->wheel_qpos[2]]) / 2;
    R(theta_right) = (d->qpos[e->wheel_qpos[1]] + d->qpos[e->wheel_qpos[3]]) / 2;
    R(v_odo) = r * (left + right) / 2;
    R(omega_odo) = r * (right - left) / w;
    int body = strcmp(S(measurement), "body") == 0;
    R(v_meas) = body ? vx : R(v_odo);
    R(omega_meas) = body ? omega : R(omega_odo);
    R(rolling_resistance_active) = R(rolling_resistance);
}

void model_start(Instance *c, double start_time) {
    Engine *e = c->engine;
    ModelState *st = &c->v.state;
    memcpy(st->mj, e->settled, sizeof e->settled);
    st->mj_size = e->mj.mj_stateSize(e->m, mjSTATE_INTEGRATION);
    st->mj[0] = start_time; /* mjSTATE_TIME comes first */
    st->phi = R(phi0);
    e->mj.mj_setState(e->m, e->d, st->mj, mjSTATE_INTEGRATION);
    e->mj.mj_forward(e->m, e->d);
    outputs(c);
}

void model_after_exchange(Instance *c) { (void)c; } /* no output reads an input of the same instant */

int model_step(Instance *c, double t, double h) {
    if (!prepare(c)) return 0; /* a restored FMU state of other fixed parameters: build for them */
    Engine *e = c->engine;
    mjModel *m = e->m;
    mjData *d = e->d;
    ModelState *st = &c->v.state;
    e->mj.mj_setState(m, d, st->mj, mjSTATE_INTEGRATION);
    memset(d->warning, 0, sizeof d->warning);
    int n = (int)ceil(h / R(timestep) - 1e-9);
    if (n < 1) n = 1;
    /* h / n to the femtosecond: a master that passes the same step in other last bits (fmpy's
     * t_{k+1} - t_k) gets the same substeps, and the same bits (MuJoCo amplifies 1e-19 s) */
    double substep = round(h / n * 1e15) / 1e15;
    m->opt.timestep = substep > 0 ? substep : h / n;
    const double r = R(wheel_radius), resistance = r * R(rolling_resistance), omega_eps = R(slip_velocity_floor) / r;
    const double left = (R(tau_left) + R(tau_dist_left)) / 2, right = (R(tau_right) + R(tau_dist_right)) / 2;
    for (int k = 0; k < n; k++) {
        for (int i = 0; i < 4; i++) {
            double spin = d->qvel[e->wheel_dof[i]];
            double drive = WY_SIGN[i] > 0 ? left : right;
            double loss = (resistance * fmax(st->normal[i], 0) + R(bearing_torque)) * tanh(spin / omega_eps);
            d->qfrc_applied[e->wheel_dof[i]] = drive - loss;
        }
        e->mj.mj_step(m, d);
        if (mujoco_warning(c, e, "in a step")) {
            log_error(c, "%s: the step from t = %.15g by %g failed in MuJoCo substep %d of %d", MODEL_IDENTIFIER, t, h,
                      k + 1, n);
            return 0;
        }
        if (k + 1 < n) { /* the next substep's loads; after the last, outputs() keeps them */
            double longitudinal[4], lateral[4];
            wheel_forces(e, st->phi, st->normal, longitudinal, lateral);
        }
    }
    d->time = t + h; /* MuJoCo's time in the state: the communication point, not a sum of substeps */
    e->mj.mj_getState(m, d, st->mj, mjSTATE_INTEGRATION);
    outputs(c);
    for (int i = 0; i < NVARS; i++)
        if (IS_OUTPUT[i] && !isfinite(c->v.real[i])) {
            log_error(c, "%s: output '%s' is %g after the step from t = %.15g", MODEL_IDENTIFIER, NAMES[i],
                      c->v.real[i], t);
            return 0;
        }
    return 1;
}
