/*
 * A composed native FMU (fuzzyslip.models.controller): parts, each one of our native twins
 * compiled apart with its own variable table behind an adapter (PARTS in composition.h),
 * stepped in a fixed order within each communication step and wired to each other and to the
 * composed FMU's own variables as the tables of composition.h say. The parts' instances live
 * inside this instance's ModelState, so the FMU state (get, set, serialize) covers them.
 *
 * With the parameter reference = "external", the reference part (the trajectory) is not
 * stepped and the reference inputs of the composed FMU take the place of its outputs.
 */
#include <stdio.h>
#include <string.h>

#include "component.h"
#include "composition.h" /* NPARTS, PARTS, part(), the link tables, REFERENCE_PART */

static int external(const Instance *c) { return strcmp(c->v.string[VR_reference], "external") == 0; }

static void copy_parameter(Instance *c, const Link *l) {
    void *p = part(c, l->part);
    const Part *in = &PARTS[l->part];
    int differs;
    switch (l->type) {
    case 'R': differs = in->reals(p)[l->inner] != c->v.real[l->outer]; in->reals(p)[l->inner] = c->v.real[l->outer]; break;
    case 'I': differs = in->integers(p)[l->inner] != c->v.integer[l->outer];
              in->integers(p)[l->inner] = c->v.integer[l->outer]; break;
    case 'B': differs = in->booleans(p)[l->inner] != c->v.boolean[l->outer];
              in->booleans(p)[l->inner] = c->v.boolean[l->outer]; break;
    default: differs = strcmp(in->string(p, l->inner), c->v.string[l->outer]) != 0;
             snprintf(in->string(p, l->inner), STRING_SIZE, "%s", c->v.string[l->outer]); break;
    }
    if (differs) in->changed(p, l->inner);
}

int model_configure(Instance *c) {
    if (!external(c) && strcmp(c->v.string[VR_reference], "internal") != 0)
        return invalid_string(c, VR_reference, "must be internal or external");
    if (!c->v.state.ready) { /* after the skeleton cleared the state: the parts at their start values */
        for (int i = 0; i < NPARTS; i++) PARTS[i].init(part(c, i), &c->cb, c->name);
        c->v.state.ready = 1;
    }
    for (size_t i = 0; i < sizeof PARAMETER_LINKS / sizeof PARAMETER_LINKS[0]; i++)
        copy_parameter(c, &PARAMETER_LINKS[i]);
    for (int i = 0; i < NPARTS; i++)
        if (!PARTS[i].configure(part(c, i))) return 0;
    return 1;
}

/* The inputs of part `i` from the composed FMU's inputs and the parts before it. */
static void inputs_of(Instance *c, int i) {
    double *reals = PARTS[i].reals(part(c, i));
    for (size_t k = 0; k < sizeof INPUT_LINKS / sizeof INPUT_LINKS[0]; k++)
        if (INPUT_LINKS[k].part == i) reals[INPUT_LINKS[k].inner] = c->v.real[INPUT_LINKS[k].outer];
    int outside = external(c);
    for (size_t k = 0; k < sizeof WIRES / sizeof WIRES[0]; k++) {
        const Wire *w = &WIRES[k];
        if (w->to_part == i && !(outside && w->from_part == REFERENCE_PART))
            reals[w->to] = PARTS[w->from_part].reals(part(c, w->from_part))[w->from];
    }
    if (outside)
        for (size_t k = 0; k < sizeof REFERENCE_LINKS / sizeof REFERENCE_LINKS[0]; k++)
            if (REFERENCE_LINKS[k].part == i) reals[REFERENCE_LINKS[k].inner] = c->v.real[REFERENCE_LINKS[k].outer];
}

static void publish(Instance *c) {
    for (size_t k = 0; k < sizeof OUTPUT_LINKS / sizeof OUTPUT_LINKS[0]; k++) {
        const Link *l = &OUTPUT_LINKS[k];
        c->v.real[l->outer] = PARTS[l->part].reals(part(c, l->part))[l->inner];
    }
}

void model_start(Instance *c, double start_time) {
    for (int i = 0; i < NPARTS; i++) PARTS[i].start(part(c, i), start_time);
    publish(c);
}

/* As a Gauss-Seidel master's initialization: each part's inputs, then its exit. */
void model_after_exchange(Instance *c) {
    for (int i = 0; i < NPARTS; i++) {
        inputs_of(c, i);
        PARTS[i].after_exchange(part(c, i));
    }
    publish(c);
}

int model_step(Instance *c, double t, double h) {
    for (int i = 0; i < NPARTS; i++) {
        if (i == REFERENCE_PART && external(c)) continue;
        inputs_of(c, i);
        if (!PARTS[i].step(part(c, i), t, h)) return 0;
    }
    publish(c);
    return 1;
}
