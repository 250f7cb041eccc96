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
 * points k with k % r == 0, over r * h (multi-rate). The caller releases the interpreter lock
 * for the call (ctypes does), so the log is encoded on another thread meanwhile.
 */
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
enum { RAN = 0, FAILED_STATUS = 1, NOT_FINITE = 2, TERMINATE_REQUESTED = 3 };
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
} Progress;

static int write_inputs(Slot *s) {
    for (size_t i = 0; i < s->n_links; i++) {
        const Link *link = &s->links[i];
        s->in_values[link->target] = link->transformed ? link->factor * *link->source + link->offset : *link->source;
    }
    if (s->n_in == 0)
        return 0;
    if (s->fmi3)
        return ((fmi3_set_float64)s->set_real)(s->component, s->in_vrs, s->n_in, s->in_values, s->n_in);
    return ((fmi2_set_real)s->set_real)(s->component, s->in_vrs, s->n_in, s->in_values);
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

/* Steps k_begin .. k_end - 1; returns Progress.outcome (RAN: all of them done). On a failure
 * Progress.step and .slot say where; the rows recorded before it stay (every completed point). */
int fuzzyslip_steps(Slot *slots, size_t n_slots, int jacobi, double t0, double h, long k_begin, long k_end,
                    Progress *p) {
    p->outcome = RAN;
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
