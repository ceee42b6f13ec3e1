/* The C speed limit for the batch benchmarks: the generated C99 kernel of
 * 656-1 driven over many trajectories, compiled with gcc -O3 -march=native
 * -fopenmp, on n_threads threads (OpenMP, a static split of the trajectories
 * like numba's chunks).  A benchmark fixture, not part of the product. */
#include <stddef.h>

#include "pspb_656_1.h"

#define N_COEFFS ((PSPB_656_1_MAX_DEGREE) + 1)
#define MAX_KNOTS 64
#define MAX_TIMES 1024

/* out: row-major n_traj x n_t x 4; returns the first error code or 0. */
int batch_full(const double *knots_b, const double *states_b, size_t n_traj, size_t n_knots,
               size_t n_cols, const double *t, size_t n_t, double *out, int n_threads)
{
    long b;
    int failed = 0;
    if (n_knots > MAX_KNOTS) return -100;
#pragma omp parallel for num_threads(n_threads) schedule(static) reduction(min : failed)
    for (b = 0; b < (long)n_traj; ++b) {
        double coeffs[(MAX_KNOTS - 1) * N_COEFFS];
        const double *knots = knots_b + b * n_knots;
        int status = pspb_656_1_coefficients(knots, n_knots, states_b + b * n_knots * n_cols,
                                             n_cols, NULL, 0, coeffs);
        if (status == 0)
            status = pspb_656_1_evaluate(coeffs, knots, n_knots, t, n_t, out + b * n_t * 4);
        if (status < failed) failed = status;
    }
    return failed;
}

/* sums: row-major n_traj x 4, the sums of P, V, A, J over t (compute-bound). */
int batch_sum(const double *knots_b, const double *states_b, size_t n_traj, size_t n_knots,
              size_t n_cols, const double *t, size_t n_t, double *sums, int n_threads)
{
    long b;
    int failed = 0;
    if (n_knots > MAX_KNOTS || n_t > MAX_TIMES) return -100;
#pragma omp parallel for num_threads(n_threads) schedule(static) reduction(min : failed)
    for (b = 0; b < (long)n_traj; ++b) {
        double coeffs[(MAX_KNOTS - 1) * N_COEFFS];
        double samples[MAX_TIMES * 4];
        const double *knots = knots_b + b * n_knots;
        size_t j, r;
        int status = pspb_656_1_coefficients(knots, n_knots, states_b + b * n_knots * n_cols,
                                             n_cols, NULL, 0, coeffs);
        if (status == 0) status = pspb_656_1_evaluate(coeffs, knots, n_knots, t, n_t, samples);
        if (status < failed) failed = status;
        for (r = 0; r < 4; ++r) sums[4 * b + r] = 0.0;
        if (status == 0)
            for (j = 0; j < n_t; ++j)
                for (r = 0; r < 4; ++r) sums[4 * b + r] += samples[4 * j + r];
    }
    return failed;
}
