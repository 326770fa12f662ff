/* The FMI 3.0 closed loop of flexarm (flexarm._fmi3), in native code: at each fixed step of
 * length h both FMUs take fmi3DoStep (the plant first), then each connection is passed on
 * (fmi3GetFloat64 of the source, fmi3SetFloat64 of the target); after every `per` steps one
 * fmi3GetFloat64 per FMU samples the outputs into row k + 1 of `data`. The same calls with the
 * same arguments, in the same order, as the Python loop it replaces, so the samples are the same
 * bit for bit; what it saves is the interpreter's cost of each call. */
#include <stdbool.h>
#include <stddef.h>

typedef int (*do_step_t)(void *instance, double current, double step, bool no_set_prior, bool *event_needed,
                         bool *terminate, bool *early_return, double *last_time);
typedef int (*get_t)(void *instance, const unsigned int *vr, size_t nvr, double *values, size_t nvalues);
typedef int (*set_t)(void *instance, const unsigned int *vr, size_t nvr, const double *values, size_t nvalues);

typedef struct {
    get_t get;
    void *source;
    const unsigned int *source_vrs;
    size_t n_source;
    set_t set;
    void *target;
    const unsigned int *target_vrs;
    size_t n_target;
    double *buffer;
    size_t total;
} link_t;

typedef struct {
    get_t get;
    void *instance;
    const unsigned int *vrs;
    size_t nvr;
    double *buffer;
    size_t total;
    const long *columns;
    const long *picks;
    size_t count;
} reader_t;

enum { FAILED_PLANT_STEP = 0, FAILED_CONTROLLER_STEP = 1, FAILED_EXCHANGE = 2, FAILED_SAMPLE = 3 };

static int exchange(const link_t *links, size_t nlinks)
{
    for (size_t i = 0; i < nlinks; i++) {
        const link_t *l = &links[i];
        int status = l->get(l->source, l->source_vrs, l->n_source, l->buffer, l->total);
        if (status > 1)
            return status;
        status = l->set(l->target, l->target_vrs, l->n_target, l->buffer, l->total);
        if (status > 1)
            return status;
    }
    return 0;
}

/* Returns the first status above fmi3Warning (with *failed_call saying which call), or 0.
 * *progress holds the sample being computed and *now the time of the step being taken, so a
 * logger called from inside a step knows when it is. */
int flexarm_loop3(do_step_t plant_step, void *plant, do_step_t controller_step, void *controller, double h,
                  long per, long n, const link_t *links, size_t nlinks, const reader_t *readers, size_t nreaders,
                  double *data, size_t ncols, volatile long *progress, volatile double *now, int *failed_call)
{
    bool event_needed, terminate, early_return;
    double last_time;
    long i = 0;
    for (long k = 0; k < n; k++) {
        *progress = k;
        for (long j = 0; j < per; j++, i++) {
            double t = (double)i * h;
            *now = t;
            int status = plant_step(plant, t, h, true, &event_needed, &terminate, &early_return, &last_time);
            if (status > 1) {
                *failed_call = FAILED_PLANT_STEP;
                return status;
            }
            status = controller_step(controller, t, h, true, &event_needed, &terminate, &early_return, &last_time);
            if (status > 1) {
                *failed_call = FAILED_CONTROLLER_STEP;
                return status;
            }
            status = exchange(links, nlinks);
            if (status > 1) {
                *failed_call = FAILED_EXCHANGE;
                return status;
            }
        }
        double *row = data + (size_t)(k + 1) * ncols;
        for (size_t r = 0; r < nreaders; r++) {
            const reader_t *rd = &readers[r];
            int status = rd->get(rd->instance, rd->vrs, rd->nvr, rd->buffer, rd->total);
            if (status > 1) {
                *failed_call = FAILED_SAMPLE;
                return status;
            }
            for (size_t c = 0; c < rd->count; c++)
                row[rd->columns[c]] = rd->buffer[rd->picks[c]];
        }
    }
    *progress = n;
    return 0;
}
