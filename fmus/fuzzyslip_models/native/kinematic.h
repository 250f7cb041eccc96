/* NativeKinematicController's state: the command of the previous step (for its derivative). */
typedef struct ModelState {
    double previous_v, previous_omega;
} ModelState;
