/* A minimal FMI 2.0 Co-Simulation master for side-by-side timing of FMU binaries in one process:
 * each case is loaded with dlopen, instantiated and initialized, then its communication steps are
 * timed as a whole (wall time over the steps / steps). The cases are run in alternating rounds
 * (case 1, case 2, ..., case 1, ...), each round `reps` times, so that a drift of the machine
 * reaches all of them alike. One JSON line per case on stdout: the per-step times in ns.
 *
 * A case is one argument, fields separated by ';':
 *   kind=plant   label=..;so=..;guid=..;ints=vr:v,..;reals=vr:v,..;input=vr;outs=vr,..;h=..;steps=..
 *       per step: fmi2SetReal(input) (left out when input is -1) + fmi2DoStep + fmi2GetReal(outs);
 *       the input is a hub PD law towards pi/2 on outs[0] (theta) and outs[1] (theta_dot).
 *   kind=loop    the plant fields, and cso=..;cguid=..;cints=..;creals=..;cins=vr,..;ctorque=vr
 *       per step: plant fmi2GetReal(outs) -> controller fmi2SetReal(cins), controller
 *       fmi2GetReal(ctorque) -> plant fmi2SetReal(input), then both fmi2DoStep.
 *   kind=plant3  the plant case through FMI 3.0 Co-Simulation: guid is the instantiation token,
 *       reals are set with fmi3SetFloat64, no ints; nvalues=N the values the outs' (array)
 *       variables hold in all, the first two theta and theta_dot. Per step: fmi3SetFloat64(input) +
 *       fmi3DoStep + fmi3GetFloat64(outs).
 *
 * Build: cc -O2 -o master bench/master.c -ldl. Usage: master ROUNDS REPS CASE... */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

typedef void *Component;
typedef int Status;
typedef struct {
    void (*logger)(void *, const char *, Status, const char *, const char *, ...);
    void *(*allocate)(size_t, size_t);
    void (*free)(void *);
    void (*step_finished)(void *, Status);
    void *env;
} Callbacks;

typedef Component (*Instantiate)(const char *, int, const char *, const char *, const Callbacks *, int, int);
typedef Status (*Setup)(Component, int, double, double, int, double);
typedef Status (*Plain)(Component);
typedef Status (*SetReal)(Component, const unsigned *, size_t, const double *);
typedef Status (*SetInteger)(Component, const unsigned *, size_t, const int *);
typedef Status (*DoStep)(Component, double, double, int);
typedef void (*FreeInstance)(Component);

typedef Component (*Instantiate3)(const char *, const char *, const char *, bool, bool, bool, bool,
                                  const unsigned *, size_t, void *,
                                  void (*)(void *, Status, const char *, const char *), void *);
typedef Status (*EnterInit3)(Component, bool, double, double, bool, double);
typedef Status (*Float64s3)(Component, const unsigned *, size_t, double *, size_t);
typedef Status (*DoStep3)(Component, double, double, bool, bool *, bool *, bool *, double *);

typedef struct {
    Instantiate3 instantiate;
    EnterInit3 enter;
    Plain exit, terminate;
    Float64s3 set_float64, get_float64; /* set_float64 takes a const buffer; the shape is the same */
    DoStep3 do_step;
    FreeInstance free_instance;
} Api3;

typedef struct {
    Instantiate instantiate;
    Setup setup;
    Plain enter, exit, terminate;
    SetReal set_real, get_real; /* get_real has the same shape with a non-const buffer */
    SetInteger set_integer;
    DoStep do_step;
    FreeInstance free_instance;
} Api;

#define MAXV 32
typedef struct {
    char label[128], kind[16], so[1024], guid[128], cso[1024], cguid[128];
    unsigned ints_vr[MAXV], reals_vr[MAXV], cints_vr[MAXV], creals_vr[MAXV], outs[MAXV], cins[MAXV];
    int ints_v[MAXV], cints_v[MAXV];
    double reals_v[MAXV], creals_v[MAXV];
    int n_ints, n_reals, n_cints, n_creals, n_outs, n_cins;
    long input, ctorque, nvalues;
    double h;
    long steps;
    Api plant, controller;
    Api3 plant3;
} Case;

static void logger(void *env, const char *name, Status s, const char *cat, const char *msg, ...) {
    (void)env;
    if (s < 2) return; /* warnings and OK messages are the FMU's business, not the timing's */
    va_list ap;
    va_start(ap, msg);
    fprintf(stderr, "[%s %d %s] ", name, s, cat);
    vfprintf(stderr, msg, ap);
    fputc('\n', stderr);
    va_end(ap);
}

static const Callbacks CALLBACKS = {logger, calloc, free, NULL, NULL};

static void die(const char *what, const char *detail) {
    fprintf(stderr, "master: %s: %s\n", what, detail);
    exit(2);
}

static void *sym(void *lib, const char *name) {
    void *p = dlsym(lib, name);
    if (!p) die("missing symbol", name);
    return p;
}

static Api load(const char *so) {
    /* RTLD_LOCAL and a fresh handle per binary: two revisions of one FMU export the same names. */
    void *lib = dlopen(so, RTLD_NOW | RTLD_LOCAL);
    if (!lib) die("dlopen", dlerror());
    Api a;
    a.instantiate = (Instantiate)sym(lib, "fmi2Instantiate");
    a.setup = (Setup)sym(lib, "fmi2SetupExperiment");
    a.enter = (Plain)sym(lib, "fmi2EnterInitializationMode");
    a.exit = (Plain)sym(lib, "fmi2ExitInitializationMode");
    a.terminate = (Plain)sym(lib, "fmi2Terminate");
    a.set_real = (SetReal)sym(lib, "fmi2SetReal");
    a.get_real = (SetReal)sym(lib, "fmi2GetReal");
    a.set_integer = (SetInteger)sym(lib, "fmi2SetInteger");
    a.do_step = (DoStep)sym(lib, "fmi2DoStep");
    a.free_instance = (FreeInstance)sym(lib, "fmi2FreeInstance");
    return a;
}

static void logger3(void *env, Status s, const char *cat, const char *msg) {
    (void)env;
    if (s < 2) return;
    fprintf(stderr, "[fmi3 %d %s] %s\n", s, cat, msg);
}

static Api3 load3(const char *so) {
    void *lib = dlopen(so, RTLD_NOW | RTLD_LOCAL);
    if (!lib) die("dlopen", dlerror());
    Api3 a;
    a.instantiate = (Instantiate3)sym(lib, "fmi3InstantiateCoSimulation");
    a.enter = (EnterInit3)sym(lib, "fmi3EnterInitializationMode");
    a.exit = (Plain)sym(lib, "fmi3ExitInitializationMode");
    a.terminate = (Plain)sym(lib, "fmi3Terminate");
    a.set_float64 = (Float64s3)sym(lib, "fmi3SetFloat64");
    a.get_float64 = (Float64s3)sym(lib, "fmi3GetFloat64");
    a.do_step = (DoStep3)sym(lib, "fmi3DoStep");
    a.free_instance = (FreeInstance)sym(lib, "fmi3FreeInstance");
    return a;
}

static int parse_vrs(const char *s, unsigned *out) {
    int n = 0;
    while (*s && n < MAXV) {
        out[n++] = (unsigned)strtoul(s, (char **)&s, 10);
        if (*s == ',') s++;
    }
    return n;
}

static int parse_pairs_int(const char *s, unsigned *vr, int *v) {
    int n = 0;
    while (*s && n < MAXV) {
        vr[n] = (unsigned)strtoul(s, (char **)&s, 10);
        if (*s++ != ':') die("bad pair list", s);
        v[n++] = (int)strtol(s, (char **)&s, 10);
        if (*s == ',') s++;
    }
    return n;
}

static int parse_pairs_real(const char *s, unsigned *vr, double *v) {
    int n = 0;
    while (*s && n < MAXV) {
        vr[n] = (unsigned)strtoul(s, (char **)&s, 10);
        if (*s++ != ':') die("bad pair list", s);
        v[n++] = strtod(s, (char **)&s);
        if (*s == ',') s++;
    }
    return n;
}

static Case parse(char *arg) {
    Case c;
    memset(&c, 0, sizeof c);
    c.input = -1;
    c.ctorque = -1;
    for (char *f = strtok(arg, ";"); f; f = strtok(NULL, ";")) {
        char *eq = strchr(f, '=');
        if (!eq) die("field without '='", f);
        *eq = 0;
        const char *k = f, *v = eq + 1;
        if (!strcmp(k, "kind")) snprintf(c.kind, sizeof c.kind, "%s", v);
        else if (!strcmp(k, "label")) snprintf(c.label, sizeof c.label, "%s", v);
        else if (!strcmp(k, "so")) snprintf(c.so, sizeof c.so, "%s", v);
        else if (!strcmp(k, "guid")) snprintf(c.guid, sizeof c.guid, "%s", v);
        else if (!strcmp(k, "cso")) snprintf(c.cso, sizeof c.cso, "%s", v);
        else if (!strcmp(k, "cguid")) snprintf(c.cguid, sizeof c.cguid, "%s", v);
        else if (!strcmp(k, "ints")) c.n_ints = parse_pairs_int(v, c.ints_vr, c.ints_v);
        else if (!strcmp(k, "cints")) c.n_cints = parse_pairs_int(v, c.cints_vr, c.cints_v);
        else if (!strcmp(k, "reals")) c.n_reals = parse_pairs_real(v, c.reals_vr, c.reals_v);
        else if (!strcmp(k, "creals")) c.n_creals = parse_pairs_real(v, c.creals_vr, c.creals_v);
        else if (!strcmp(k, "outs")) c.n_outs = parse_vrs(v, c.outs);
        else if (!strcmp(k, "cins")) c.n_cins = parse_vrs(v, c.cins);
        else if (!strcmp(k, "input")) c.input = strtol(v, NULL, 10);
        else if (!strcmp(k, "ctorque")) c.ctorque = strtol(v, NULL, 10);
        else if (!strcmp(k, "nvalues")) c.nvalues = strtol(v, NULL, 10);
        else if (!strcmp(k, "h")) c.h = strtod(v, NULL);
        else if (!strcmp(k, "steps")) c.steps = strtol(v, NULL, 10);
        else die("unknown field", k);
    }
    if (!c.so[0] || !c.guid[0] || c.h <= 0 || c.steps <= 0) die("incomplete case", c.label);
    return c;
}

static Component start(const Api *a, const char *name, const char *guid, const unsigned *ivr,
                       const int *iv, int ni, const unsigned *rvr, const double *rv, int nr) {
    Component c = a->instantiate(name, 1, guid, "file:///tmp", &CALLBACKS, 0, 0);
    if (!c) die("fmi2Instantiate failed", name);
    Status s = 0;
    for (int i = 0; i < ni; i++) s |= a->set_integer(c, &ivr[i], 1, &iv[i]);
    for (int i = 0; i < nr; i++) s |= a->set_real(c, &rvr[i], 1, &rv[i]);
    s |= a->setup(c, 0, 0.0, 0.0, 0, 0.0);
    s |= a->enter(c);
    s |= a->exit(c);
    if (s > 1) die("set-up failed", name);
    return c;
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* One timed run of an FMI 3.0 plant case: ns per communication step. */
static double run3(Case *c) {
    const Api3 *p = &c->plant3;
    Component plant = p->instantiate("plant", c->guid, NULL, false, false, false, false, NULL, 0, NULL,
                                     logger3, NULL);
    if (!plant) die("fmi3InstantiateCoSimulation failed", c->label);
    Status s = 0;
    for (int i = 0; i < c->n_reals; i++)
        s |= p->set_float64(plant, &c->reals_vr[i], 1, &c->reals_v[i], 1);
    s |= p->enter(plant, false, 0.0, 0.0, false, 0.0);
    s |= p->exit(plant);
    if (s > 1) die("set-up failed", c->label);
    double y[MAXV] = {0};
    unsigned in = (unsigned)c->input;
    size_t nv = (size_t)c->nvalues;
    bool event, terminate, early;
    double last;
    s |= p->get_float64(plant, c->outs, c->n_outs, y, nv);
    double t0 = now();
    for (long i = 0; i < c->steps; i++) {
        double t = i * c->h, torque = 8.0 * (1.5707963267948966 - y[0]) - 4.0 * y[1];
        s |= p->set_float64(plant, &in, 1, &torque, 1);
        s |= p->do_step(plant, t, c->h, true, &event, &terminate, &early, &last);
        s |= p->get_float64(plant, c->outs, c->n_outs, y, nv);
    }
    double wall = now() - t0;
    if (s > 1) die("a step failed", c->label);
    p->terminate(plant);
    p->free_instance(plant);
    return wall / c->steps * 1e9;
}

/* One timed run of a case: ns per communication step. */
static double run(Case *c) {
    if (!strcmp(c->kind, "plant3")) return run3(c);
    const Api *p = &c->plant;
    Component plant = start(p, "plant", c->guid, c->ints_vr, c->ints_v, c->n_ints, c->reals_vr,
                            c->reals_v, c->n_reals);
    Component ctrl = NULL;
    const Api *q = &c->controller;
    int loop = !strcmp(c->kind, "loop");
    if (loop)
        ctrl = start(q, "controller", c->cguid, c->cints_vr, c->cints_v, c->n_cints,
                     c->creals_vr, c->creals_v, c->n_creals);
    double y[MAXV] = {0};
    unsigned in = (unsigned)c->input, ct = (unsigned)c->ctorque;
    Status s = 0;
    if (!loop) s |= p->get_real(plant, c->outs, c->n_outs, y);
    double t0 = now();
    for (long i = 0; i < c->steps; i++) {
        double t = i * c->h, torque;
        if (loop) {
            s |= p->get_real(plant, c->outs, c->n_outs, y);
            s |= q->set_real(ctrl, c->cins, c->n_cins, y);
            s |= q->get_real(ctrl, &ct, 1, &torque);
            s |= p->set_real(plant, &in, 1, &torque);
            s |= p->do_step(plant, t, c->h, 1);
            s |= q->do_step(ctrl, t, c->h, 1);
        } else {
            if (c->input >= 0) {
                torque = 8.0 * (1.5707963267948966 - y[0]) - 4.0 * y[1];
                s |= p->set_real(plant, &in, 1, &torque);
            }
            s |= p->do_step(plant, t, c->h, 1);
            s |= p->get_real(plant, c->outs, c->n_outs, y);
        }
    }
    double wall = now() - t0;
    if (s > 1) die("a step failed", c->label);
    p->terminate(plant);
    p->free_instance(plant);
    if (loop) {
        q->terminate(ctrl);
        q->free_instance(ctrl);
    }
    return wall / c->steps * 1e9;
}

int main(int argc, char **argv) {
    if (argc < 4) {
        fprintf(stderr, "usage: master ROUNDS REPS CASE...\n");
        return 2;
    }
    int rounds = atoi(argv[1]), reps = atoi(argv[2]), n = argc - 3;
    Case *cases = calloc(n, sizeof(Case));
    double *ns = calloc((size_t)n * rounds * reps, sizeof(double));
    for (int i = 0; i < n; i++) {
        cases[i] = parse(argv[i + 3]);
        if (!strcmp(cases[i].kind, "plant3")) {
            if (cases[i].nvalues <= 0 || cases[i].nvalues > MAXV) die("plant3 needs nvalues", cases[i].label);
            cases[i].plant3 = load3(cases[i].so);
        } else
            cases[i].plant = load(cases[i].so);
        if (!strcmp(cases[i].kind, "loop")) cases[i].controller = load(cases[i].cso);
        run(&cases[i]); /* warm-up: page faults, caches, the CPU's clock */
    }
    for (int r = 0; r < rounds; r++)
        for (int i = 0; i < n; i++)
            for (int k = 0; k < reps; k++) ns[((size_t)i * rounds + r) * reps + k] = run(&cases[i]);
    for (int i = 0; i < n; i++) {
        printf("{\"label\": \"%s\", \"kind\": \"%s\", \"h\": %g, \"steps\": %ld, \"ns\": [", cases[i].label,
               cases[i].kind, cases[i].h, cases[i].steps);
        for (int j = 0; j < rounds * reps; j++)
            printf("%s%.2f", j ? ", " : "", ns[(size_t)i * rounds * reps + j]);
        printf("]}\n");
    }
    return 0;
}
