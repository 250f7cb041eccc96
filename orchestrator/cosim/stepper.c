/* The master's compiled stepping loop (fuzzyslip.cosim.compiled): the Float64 fast path of
 * fuzzyslip.cosim.algorithm in C, for runs whose connections are all 64-bit floats between
 * co-simulation instances (FMI 2.0 or 3.0).
 *
 * One call runs the communication steps k_begin .. k_end - 1 of a run: per step the inputs
 * copied from the sources' output buffers (a unit map's factor and offset applied), the
 * instances stepped in the algorithm's order (Gauss-Seidel: each writes, steps and reads in
 * turn; Jacobi: all write, all step, all read), their outputs read, every status checked,
 * every value read checked finite, and the observed outputs (the first n_observed of a slot's
 * outputs) recorded as a row at each of the slot's logged points. The buffers are the Python
 * slots' own ctypes arrays, so Python sees the same values between calls. The call returns
 * at the first failure with what failed: Python raises the error the Python loop would.
 *
 * Time advances as t0 + k * h, as in the Python loop; a slot with ratio r steps at the
 * points k with k % r == 0, over r * h (multi-rate). After the steps to a point, each algebraic
 * loop whose period divides the point is solved (solve_loop: fuzzyslip.cosim.loop_solver's
 * iteration, operation for operation) before the point's outputs are recorded. The caller releases the interpreter lock
 * for the call (ctypes does), so the log is encoded on another thread meanwhile.
 */
#include <float.h>
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <string.h>

typedef unsigned int value_reference;

/* the FMI functions the loop calls, FMI 2.0 and 3.0 (fmi2Boolean is an int, fmi3Boolean a bool) */
typedef int (*fmi2_set_real)(void *, const value_reference *, size_t, const double *);
typedef int (*fmi2_get_real)(void *, const value_reference *, size_t, double *);
typedef int (*fmi2_do_step)(void *, double, double, int);
typedef int (*fmi3_set_float64)(void *, const value_reference *, size_t, const double *, size_t);
typedef int (*fmi3_get_float64)(void *, const value_reference *, size_t, double *, size_t);
typedef int (*fmi3_do_step)(void *, double, double, bool, bool *, bool *, bool *, double *);

enum { STATUS_WARNING = 1 };
/* what a call ended with (Progress.outcome) */
enum { RAN = 0, FAILED_STATUS = 1, NOT_FINITE = 2, TERMINATE_REQUESTED = 3, LOOP_NOT_CONVERGED = 4, LOOP_DIVERGED = 5 };
/* the FMI call that failed (Progress.call) */
enum { CALL_SET = 0, CALL_STEP = 1, CALL_GET = 2 };

/* one connection into a slot: a value in the source's output buffer to an input */
typedef struct {
    const double *source;
    size_t target;
    int transformed; /* 0: copied as it is (a -0.0 stays -0.0); 1: factor * value + offset */
    double factor;
    double offset;
} Link;

typedef struct {
    void *component;
    int fmi3;
    long ratio;
    void *set_real;
    void *get_real;
    void *do_step;
    size_t n_in;
    const value_reference *in_vrs;
    double *in_values;
    size_t n_links;
    const Link *links;
    size_t n_out;
    const value_reference *out_vrs;
    double *out_values;
    size_t n_observed;
    long period;    /* the slot's outputs are recorded at the points k with k % period == 0 */
    double *record; /* room for the rows of one call, n_observed values each */
    volatile size_t rows; /* out: the rows recorded so far by the call (the watchdog's thread reads it) */
} Slot;

typedef struct {
    volatile long step; /* the step in progress and the slot in it: the watchdog reads them */
    volatile long slot;
    int outcome;
    int call;
    int status;
    long loop; /* the loop that failed (LOOP_NOT_CONVERGED, LOOP_DIVERGED, or an FMU call in it), else -1 */
} Progress;

/* An algebraic loop (fuzzyslip.cosim.loop_solver.LoopSolver): its unknowns are inputs of its
 * slots, each carried by a link from an output of one of them. The arrays are Python's. */
typedef struct {
    size_t n;
    const long *target_slot;      /* per unknown: the slot whose input it is */
    const size_t *target;         /* and the input's index in that slot's in_values */
    const double *const *source;  /* the output carrying it, in its slot's out_values */
    const int *transformed;       /* 1: factor * value + offset */
    const double *factor;
    const double *offset;
    size_t n_targets;
    const long *targets; /* the slots whose inputs are set at an evaluation */
    size_t n_sources;
    const long *sources; /* the slots whose outputs are read at an evaluation */
    long period;         /* solved at the points k with k % period == 0 */
    int solve;           /* 0 (loops = "delay"): only the bound is checked */
    double tolerance, bound;
    long max_iterations;
    int has_jacobian;
    double *jacobian; /* n * n, row-major; kept from point to point */
    double *work;     /* 8 n + n * n doubles */
    /* out */
    double residual;       /* the last residual norm (LOOP_NOT_CONVERGED) */
    long failed_unknown;   /* LOOP_DIVERGED: the unknown out of bounds, its value, and whether */
    double failed_value;   /* it was the input (0) or the value carried for it (1) */
    int failed_carried;
    long iterations;       /* over the run */
    long evaluations;
} Loop;

static void copy_links(Slot *s) {
    for (size_t i = 0; i < s->n_links; i++) {
        const Link *link = &s->links[i];
        s->in_values[link->target] = link->transformed ? link->factor * *link->source + link->offset : *link->source;
    }
}

static int send_inputs(Slot *s) {
    if (s->n_in == 0)
        return 0;
    if (s->fmi3)
        return ((fmi3_set_float64)s->set_real)(s->component, s->in_vrs, s->n_in, s->in_values, s->n_in);
    return ((fmi2_set_real)s->set_real)(s->component, s->in_vrs, s->n_in, s->in_values);
}

static int write_inputs(Slot *s) {
    copy_links(s);
    return send_inputs(s);
}

static int do_step(Slot *s, double t, double h, bool *terminate) {
    if (!s->fmi3)
        return ((fmi2_do_step)s->do_step)(s->component, t, h, 1);
    bool event_handling_needed = false, early_return = false;
    double last_successful_time = t;
    return ((fmi3_do_step)s->do_step)(s->component, t, h, true, &event_handling_needed, terminate, &early_return,
                                      &last_successful_time);
}

static int read_outputs(Slot *s) {
    if (s->n_out == 0)
        return 0;
    if (s->fmi3)
        return ((fmi3_get_float64)s->get_real)(s->component, s->out_vrs, s->n_out, s->out_values, s->n_out);
    return ((fmi2_get_real)s->get_real)(s->component, s->out_vrs, s->n_out, s->out_values);
}

static bool all_finite(const Slot *s) {
    for (size_t i = 0; i < s->n_out; i++)
        if (!isfinite(s->out_values[i]))
            return false;
    return true;
}

static int fail(Progress *p, int outcome, int call, int status) {
    p->outcome = outcome;
    p->call = call;
    p->status = status;
    return outcome;
}

/* the three phases of one slot's step; each returns RAN or what ended the call */
static int phase_write(Slot *s, Progress *p) {
    int status = write_inputs(s);
    return status > STATUS_WARNING ? fail(p, FAILED_STATUS, CALL_SET, status) : RAN;
}

static int phase_step(Slot *s, double t, double h, Progress *p) {
    bool terminate = false;
    int status = do_step(s, t, s->ratio * h, &terminate);
    if (status > STATUS_WARNING)
        return fail(p, FAILED_STATUS, CALL_STEP, status);
    return terminate ? fail(p, TERMINATE_REQUESTED, CALL_STEP, status) : RAN;
}

static int phase_read(Slot *s, Progress *p) {
    int status = read_outputs(s);
    if (status > STATUS_WARNING)
        return fail(p, FAILED_STATUS, CALL_GET, status);
    return all_finite(s) ? RAN : fail(p, NOT_FINITE, CALL_GET, status);
}

/* ---- the loop solver: fuzzyslip.cosim.loop_solver, operation for operation ---- */
#define FAST_CONTRACTION 0.1
#define NEWTON_PROGRESS 0.5
#define FD_STEP sqrt(DBL_EPSILON)

static double residual_norm(const double *r, const double *u, size_t n) {
    double worst = 0.0;
    for (size_t j = 0; j < n; j++) {
        double scaled = fabs(r[j]) / (1.0 + fabs(u[j]));
        if (scaled > worst)
            worst = scaled;
    }
    return worst;
}

/* s with J s = -r by Gaussian elimination with partial pivoting (a, b: work); 0 if singular */
static int newton_step(const double *jacobian, const double *r, size_t n, double *a, double *b, double *s) {
    memcpy(a, jacobian, n * n * sizeof(double));
    for (size_t i = 0; i < n; i++)
        b[i] = -r[i];
    for (size_t col = 0; col < n; col++) {
        size_t pivot = col;
        for (size_t row = col + 1; row < n; row++)
            if (fabs(a[row * n + col]) > fabs(a[pivot * n + col]))
                pivot = row;
        if (a[pivot * n + col] == 0.0)
            return 0;
        if (pivot != col) {
            for (size_t k = 0; k < n; k++) {
                double swap = a[col * n + k];
                a[col * n + k] = a[pivot * n + k];
                a[pivot * n + k] = swap;
            }
            double swap = b[col];
            b[col] = b[pivot];
            b[pivot] = swap;
        }
        for (size_t row = col + 1; row < n; row++) {
            double factor = a[row * n + col] / a[col * n + col];
            for (size_t k = col; k < n; k++)
                a[row * n + k] -= factor * a[col * n + k];
            b[row] -= factor * b[col];
        }
    }
    for (size_t row = n; row-- > 0;) {
        double total = b[row];
        for (size_t k = row + 1; k < n; k++)
            total -= a[row * n + k] * s[k];
        s[row] = total / a[row * n + row];
    }
    return 1;
}

static void broyden_update(double *jacobian, const double *s, const double *dr, size_t n) {
    double ss = 0.0;
    for (size_t k = 0; k < n; k++)
        ss += s[k] * s[k];
    if (ss == 0.0)
        return;
    for (size_t i = 0; i < n; i++) {
        double js = 0.0;
        for (size_t k = 0; k < n; k++)
            js += jacobian[i * n + k] * s[k];
        double scale = (dr[i] - js) / ss;
        for (size_t k = 0; k < n; k++)
            jacobian[i * n + k] += scale * s[k];
    }
}

static void carried(const Loop *loop, double *g) {
    for (size_t j = 0; j < loop->n; j++)
        g[j] = loop->transformed[j] ? loop->factor[j] * *loop->source[j] + loop->offset[j] : *loop->source[j];
}

static int out_of_bound(Loop *loop, const double *values, int carried_values, Progress *p) {
    for (size_t j = 0; j < loop->n; j++)
        if (!(fabs(values[j]) <= loop->bound)) {
            loop->failed_unknown = (long)j;
            loop->failed_value = values[j];
            loop->failed_carried = carried_values;
            p->outcome = LOOP_DIVERGED;
            return 1;
        }
    return 0;
}

/* g(u): the inputs u set, the loop's outputs read again; RAN or what failed */
static int evaluate(Loop *loop, Slot *slots, const double *u, double *g, Progress *p) {
    if (out_of_bound(loop, u, 0, p))
        return LOOP_DIVERGED;
    for (size_t j = 0; j < loop->n; j++)
        slots[loop->target_slot[j]].in_values[loop->target[j]] = u[j];
    for (size_t i = 0; i < loop->n_targets; i++) {
        Slot *s = &slots[loop->targets[i]];
        p->slot = loop->targets[i];
        int status = send_inputs(s);
        if (status > STATUS_WARNING)
            return fail(p, FAILED_STATUS, CALL_SET, status);
    }
    for (size_t i = 0; i < loop->n_sources; i++) {
        p->slot = loop->sources[i];
        if (phase_read(&slots[loop->sources[i]], p) != RAN)
            return p->outcome;
    }
    loop->evaluations++;
    carried(loop, g);
    return out_of_bound(loop, g, 1, p) ? LOOP_DIVERGED : RAN;
}

static int solve_loop(Loop *loop, Slot *slots, Progress *p) {
    size_t n = loop->n;
    double *u = loop->work, *g = u + n, *r = g + n, *u_next = r + n, *r_next = u_next + n, *s = r_next + n,
           *b = s + n, *column = b + n, *a = column + n;
    for (size_t j = 0; j < n; j++)
        u[j] = slots[loop->target_slot[j]].in_values[loop->target[j]];
    carried(loop, g);
    if (!loop->solve)
        return out_of_bound(loop, g, 1, p) ? LOOP_DIVERGED : RAN;
    for (size_t j = 0; j < n; j++)
        r[j] = g[j] - u[j];
    double norm = residual_norm(r, u, n);
    int newton = loop->has_jacobian;
    long iterations = 0;
    int outcome;
    while (norm > loop->tolerance) {
        if (iterations == loop->max_iterations) {
            loop->residual = norm;
            p->outcome = LOOP_NOT_CONVERGED;
            return LOOP_NOT_CONVERGED;
        }
        iterations++;
        double norm_next;
        if (!newton) {
            memcpy(u_next, g, n * sizeof(double));
            if ((outcome = evaluate(loop, slots, u_next, g, p)) != RAN)
                return outcome;
            for (size_t j = 0; j < n; j++)
                r_next[j] = g[j] - u_next[j];
            norm_next = residual_norm(r_next, u_next, n);
            if (norm_next > FAST_CONTRACTION * norm) {
                newton = 1;
                loop->has_jacobian = 0;
            }
        } else {
            if (!loop->has_jacobian) { /* forward differences, a column per evaluation */
                for (size_t j = 0; j < n; j++) {
                    memcpy(u_next, u, n * sizeof(double));
                    u_next[j] = u[j] + FD_STEP * fmax(fabs(u[j]), 1.0);
                    double delta = u_next[j] - u[j];
                    if ((outcome = evaluate(loop, slots, u_next, column, p)) != RAN)
                        return outcome;
                    for (size_t i = 0; i < n; i++)
                        loop->jacobian[i * n + j] = ((column[i] - u_next[i]) - r[i]) / delta;
                }
                loop->has_jacobian = 1;
            }
            if (!newton_step(loop->jacobian, r, n, a, b, s)) { /* singular: a fixed-point step */
                memcpy(s, r, n * sizeof(double));
                loop->has_jacobian = 0;
            }
            for (size_t j = 0; j < n; j++)
                u_next[j] = u[j] + s[j];
            if ((outcome = evaluate(loop, slots, u_next, g, p)) != RAN)
                return outcome;
            for (size_t j = 0; j < n; j++)
                r_next[j] = g[j] - u_next[j];
            norm_next = residual_norm(r_next, u_next, n);
            if (loop->has_jacobian) {
                if (norm_next > NEWTON_PROGRESS * norm)
                    loop->has_jacobian = 0;
                else {
                    for (size_t j = 0; j < n; j++)
                        column[j] = r_next[j] - r[j];
                    broyden_update(loop->jacobian, s, column, n);
                }
            }
        }
        memcpy(u, u_next, n * sizeof(double));
        memcpy(r, r_next, n * sizeof(double));
        norm = norm_next;
    }
    loop->iterations += iterations;
    return RAN;
}

/* Steps k_begin .. k_end - 1; returns Progress.outcome (RAN: all of them done). On a failure
 * Progress.step and .slot say where; the rows recorded before it stay (every completed point). */
int fuzzyslip_steps(Slot *slots, size_t n_slots, Loop *loops, size_t n_loops, int jacobi, double t0, double h,
                    long k_begin, long k_end, Progress *p) {
    p->outcome = RAN;
    p->loop = -1;
    for (size_t i = 0; i < n_slots; i++)
        slots[i].rows = 0;
    for (long k = k_begin; k < k_end; k++) {
        double t = t0 + k * h;
        p->step = k;
        if (jacobi) {
            for (size_t i = 0; i < n_slots; i++) {
                p->slot = (long)i;
                if (k % slots[i].ratio == 0 && phase_write(&slots[i], p) != RAN)
                    return p->outcome;
            }
            for (size_t i = 0; i < n_slots; i++) {
                p->slot = (long)i;
                if (k % slots[i].ratio == 0 && phase_step(&slots[i], t, h, p) != RAN)
                    return p->outcome;
            }
            for (size_t i = 0; i < n_slots; i++) {
                p->slot = (long)i;
                if (k % slots[i].ratio == 0 && phase_read(&slots[i], p) != RAN)
                    return p->outcome;
            }
        } else {
            for (size_t i = 0; i < n_slots; i++) {
                if (k % slots[i].ratio != 0)
                    continue;
                p->slot = (long)i;
                if (phase_write(&slots[i], p) != RAN || phase_step(&slots[i], t, h, p) != RAN ||
                    phase_read(&slots[i], p) != RAN)
                    return p->outcome;
            }
        }
        for (size_t i = 0; i < n_loops; i++) {
            if ((k + 1) % loops[i].period != 0)
                continue;
            p->loop = (long)i;
            if (solve_loop(&loops[i], slots, p) != RAN)
                return p->outcome;
            p->loop = -1;
        }
        for (size_t i = 0; i < n_slots; i++) {
            Slot *s = &slots[i];
            if (s->n_observed && (k + 1) % s->period == 0) {
                memcpy(s->record + s->rows * s->n_observed, s->out_values, s->n_observed * sizeof(double));
                s->rows++;
            }
        }
    }
    return RAN;
}
