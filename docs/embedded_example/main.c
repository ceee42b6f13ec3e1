/* A minimal firmware-style use of a generated table: coefficients once per
 * gait cycle, then P, V, A, J at the control rate.  Build: make TABLE=656_1 */
#include <stdio.h>

#include PSPB_HEADER

#define N_PHASES 2
#define N_KNOTS (N_PHASES * 3 + 1)
#define N_COLS 4

int main(void)
{
    /* Knots and hip states (deg, deg/s, deg/s^2, deg/s^3) of one gait cycle. */
    static const double knots[N_KNOTS] = {0.0, 0.12, 0.48, 0.6, 0.68, 0.92, 1.0};
    static const double states[N_KNOTS * N_COLS] = {
        12.9, -52.0, 560.0, 15000.0,   11.2, -34.0, -1660.0, -11000.0,
        -5.6, -20.0, 110.0, 1700.0,    -3.3, 100.0, 2000.0, 5200.0,
        9.9, 194.0, -640.0, -57000.0,  17.8, -83.0, 170.0, 20000.0,
        12.4, -52.0, 560.0, 15000.0,
    };
    static const double interior[1] = {0.0};   /* unused by 656-1 */
    double coeffs[(N_KNOTS - 1) * 8];          /* room for MAX_DEGREE + 1 <= 8 */
    double t[3] = {0.0, 0.3, 0.75};
    double out[3 * 4];
    int i, status;

    status = PSPB_COEFFICIENTS(knots, N_KNOTS, states, N_COLS, interior, 0, coeffs);
    if (status != PSPB_OK) { fprintf(stderr, "coefficients: error %d\n", status); return 1; }
    status = PSPB_EVALUATE(coeffs, knots, N_KNOTS, t, 3, out);
    if (status != PSPB_OK) { fprintf(stderr, "evaluate: error %d\n", status); return 1; }
    for (i = 0; i < 3; ++i)
        printf("%.17g %.17g %.17g %.17g %.17g\n", t[i], out[4 * i], out[4 * i + 1],
               out[4 * i + 2], out[4 * i + 3]);
    return 0;
}
