/* NativePlant's state: the model constants, the state vector and the integrator's state. */
#define NX 10
#define NS 5
#define MODEL_STATES NX /* Model Exchange: X is the continuous state (model_get_states) */

typedef struct {
    double m, r, w, wx[4], wy[4], n0[4], cx[4], cy[4], omega_eps, i_s, two_mu_lam, lam2, floor_v, ky,
        fr, mb, iz, g, h;
} Model;

typedef struct ModelState {
    double X[NX];
    /* cached Jacobian, W^-1 and coupling for the substep w_h, and the proposed substep */
    double jac[NX][NS], w_inv[NS][NS], coupling[NX][NS], w_h, proposal;
    int jac_age, jac_valid;
    Model model;
} ModelState;
