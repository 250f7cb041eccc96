/* NativeAdaptiveFuzzyController's state: the membership grid and Gamma_hat (rules x 2). */
#define MAX_INPUTS 4
#define MAX_MEMBERSHIPS 16
#define MAX_RULES 1024

typedef struct ModelState {
    int inputs;                                   /* 2, or 4 with use_command_derivative */
    int counts[MAX_INPUTS];
    double centres[MAX_INPUTS][MAX_MEMBERSHIPS], widths[MAX_INPUTS][MAX_MEMBERSHIPS];
    int rules;
    double gamma_hat[MAX_RULES][2];
} ModelState;
