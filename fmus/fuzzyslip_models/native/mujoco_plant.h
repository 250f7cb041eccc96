/* MujocoPlant's state: MuJoCo's integration state as plain data (mj_getState with
 * mjSTATE_INTEGRATION: time, positions, velocities, warm start, applied forces), so that an FMU
 * state is a copy of the values alone; the mjModel and the mjData it is stepped in live in the
 * instance's engine (mujoco_plant.c). */
#define MJ_STATE_MAX 512 /* doubles; the robot's MJCF needs fewer (checked when it is compiled) */

typedef struct ModelState {
    double mj[MJ_STATE_MAX];
    int mj_size;
    double phi;       /* the heading, continuous: the last one, for unwrapping the next */
    double normal[4]; /* each wheel's normal force in the last substep: its rolling resistance */
} ModelState;
