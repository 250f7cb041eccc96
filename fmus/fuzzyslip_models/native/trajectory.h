/* NativeReferenceTrajectory's state: the velocity profile and the cached position knots. */
#define MAX_SEGMENTS 2
#define MAX_KNOTS 16384 /* 0.05 s apart: 819 s of path; beyond, positions are integrated from the last knot */

typedef struct ModelState {
    double speed, t_accel, t_brake_start, t_brake;
    int segments;
    double seg_start[MAX_SEGMENTS], seg_end[MAX_SEGMENTS], seg_rate[MAX_SEGMENTS], seg_ramp[MAX_SEGMENTS];
    int knots;
    double knot_x[MAX_KNOTS], knot_y[MAX_KNOTS];
} ModelState;
