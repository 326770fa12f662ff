/* The sampling loop of flexarm's closed loop, in native code: n calls of the container's
 * fmi2DoStep over `interval` (each covering interval / step fixed steps inside the container),
 * each followed by one fmi2GetReal of the sampled outputs into row k + 1 of `data`. The same
 * calls with the same arguments as the Python loop it replaces, so the samples are the same bit
 * for bit; what it saves is the Python interpreter's few microseconds per sample. */
#include <stddef.h>

typedef int (*do_step_t)(void *component, double current, double step, int no_set_prior);
typedef int (*get_real_t)(void *component, const unsigned int *vr, size_t nvr, double *values);

/* Returns the first status above fmi2Warning (and in *failed_call 0 for fmi2DoStep, 1 for
 * fmi2GetReal), or 0. *progress holds the index of the sample being computed, so a logger
 * called from inside a step knows the time the step started at. */
int flexarm_sample(do_step_t do_step, get_real_t get_real, void *component, double interval, long n,
                   const unsigned int *vrs, size_t nvr, double *data, volatile long *progress,
                   int *failed_call)
{
    for (long k = 0; k < n; k++) {
        *progress = k;
        int status = do_step(component, (double)k * interval, interval, 1);
        if (status > 1) {
            *failed_call = 0;
            return status;
        }
        status = get_real(component, vrs, nvr, data + (size_t)(k + 1) * nvr);
        if (status > 1) {
            *failed_call = 1;
            return status;
        }
    }
    *progress = n;
    return 0;
}

typedef int (*directional_t)(void *component, const unsigned int *unknowns, size_t nu,
                             const unsigned int *knowns, size_t nk, const double *seed,
                             double *out);

/* d unknowns / d knowns of one FMU instance, column j from fmi2GetDirectionalDerivative seeded
 * with 1 on knowns[j] alone, into jacobian[i * nk + j] (row-major): the calls a column-by-column
 * loop in Python makes, in one native call. Returns the first status above fmi2Warning (the
 * column it failed at in *failed_column), else 0. */
int flexarm_jacobian(directional_t directional, void *component, const unsigned int *unknowns,
                     size_t nu, const unsigned int *knowns, size_t nk, double *jacobian,
                     double *column, long *failed_column)
{
    const double one = 1.0;
    for (size_t j = 0; j < nk; j++) {
        int status = directional(component, unknowns, nu, knowns + j, 1, &one, column);
        if (status > 1) {
            *failed_column = (long)j;
            return status;
        }
        for (size_t i = 0; i < nu; i++)
            jacobian[i * nk + j] = column[i];
    }
    return 0;
}
