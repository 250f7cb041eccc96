/* NativeReferenceTrajectory's state: the velocity profile and the cached position knots. */
#define MAX_SEGMENTS 2
/* The latest position knots kept, 0.05 s apart (205 s of path), knot k at k % KNOT_WINDOW: the
 * state stays this size however long the run; a time before them (a rollback of minutes)
 * integrates the knots again from the start, to the same bits. */
#define KNOT_WINDOW 4096

typedef struct ModelState {
    double speed, t_accel, t_brake_start, t_brake;
    int segments;
    double seg_start[MAX_SEGMENTS], seg_end[MAX_SEGMENTS], seg_rate[MAX_SEGMENTS], seg_ramp[MAX_SEGMENTS];
    long knots; /* knots computed: 0 .. knots - 1, the latest KNOT_WINDOW of them kept */
    double knot_x[KNOT_WINDOW], knot_y[KNOT_WINDOW];
} ModelState;
