/* mujoco_exo5: the MuJoCo peer of the benchmark driven through MuJoCo's C API from a compiled loop, the
 * counterpart of bench_master (examples/examples/bench_master.rs), which drives our FMU from Rust.
 *
 *   mujoco_exo5 --model MODEL.xml --input INPUT.txt [--substeps N] [--reps R] [--traj OUT.csv]
 *               [--step-only-reps K]
 *
 * MODEL.xml is the MJCF that bench/peers/mujoco_exo5.py writes (mjcf(): the same chain, integrator and
 * timestep as the Python-loop peer); INPUT.txt is what bench/run_bench.py writes from bench/peers/common.py,
 * whitespace-separated numbers:
 *   n_steps h
 *   KP[5] KI[5]
 *   phi0[5] dphi0[5] xi0[5]
 *   n_steps rows of dphi_ref[5] tau_ff[5]
 * so that the controller's gains, the feed-forward table and the start state are the Python peer's, bit for
 * bit (written with repr, read with strtod).
 *
 * One run, as MujocoExo5.run does it: mj_resetData; qpos of the hinges phi0 and of the slides xi0, qvel of
 * the hinges dphi0 and of the slides 0; mj_forward; then per communication step k: read phi and dphi (qpos,
 * qvel), e = dphi_ref(k) - dphi, I += e h, tau = (tau_ff(k) + KP e) + KI I (the operations of
 * common.Controller and bench_master, in that order), qfrc_applied of the hinges = tau, N x mj_step. The
 * stepping loop (first read to last mj_step) is timed on its own (phase_s), and reset to the last step
 * (run_s). One untimed warm-up run, then `reps` timed runs; it also times 360 x N mj_step alone with the
 * inputs held (step_only_s, as MujocoExo5.stepping_only), K times (default max(3, reps); 0: not at all, for
 * instruction counts per run). Prints one JSON line: medians and minima.
 *
 * Built by bench/run_bench.py against the headers and libmujoco.so of the `mujoco` wheel:
 *   gcc -O2 -Wall -Wextra -ffp-contract=off -I SITE/mujoco/include mujoco_exo5.c -o mujoco_exo5
 *       SITE/mujoco/libmujoco.so.X -Wl,-rpath,SITE/mujoco
 * (-ffp-contract=off: no fused multiply-add in the controller, as in Python and in the Rust master). */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <mujoco/mujoco.h>

#define NL 5

struct input {
    int n_steps;
    double h;
    double kp[NL], ki[NL];
    double phi0[NL], dphi0[NL], xi0[NL];
    double *dphi_ref; /* n_steps x NL */
    double *tau_ff;   /* n_steps x NL */
};

struct chain {
    int qadr_phi[NL], qadr_xi[NL], dadr_phi[NL], dadr_xi[NL];
};

static void die(const char *msg, const char *what) {
    fprintf(stderr, "mujoco_exo5: error: %s%s%s\n", msg, what ? ": " : "", what ? what : "");
    exit(1);
}

static double now_s(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double read_num(FILE *f, const char *what) {
    char tok[64];
    if (fscanf(f, "%63s", tok) != 1) die("input ends early", what);
    char *end;
    errno = 0;
    double x = strtod(tok, &end);
    if (*end != '\0' || errno == ERANGE) die("not a number in the input", tok);
    return x;
}

static void read_vec(FILE *f, double *v, int n, const char *what) {
    for (int i = 0; i < n; i++) v[i] = read_num(f, what);
}

static struct input read_input(const char *path) {
    FILE *f = fopen(path, "r");
    if (!f) die("cannot open the input", path);
    struct input in;
    double n = read_num(f, "n_steps");
    if (n < 1 || n > 1e7 || n != (double)(int)n) die("bad n_steps in the input", path);
    in.n_steps = (int)n;
    in.h = read_num(f, "h");
    read_vec(f, in.kp, NL, "KP");
    read_vec(f, in.ki, NL, "KI");
    read_vec(f, in.phi0, NL, "phi0");
    read_vec(f, in.dphi0, NL, "dphi0");
    read_vec(f, in.xi0, NL, "xi0");
    in.dphi_ref = malloc(sizeof(double) * NL * (size_t)in.n_steps);
    in.tau_ff = malloc(sizeof(double) * NL * (size_t)in.n_steps);
    if (!in.dphi_ref || !in.tau_ff) die("out of memory", NULL);
    for (int k = 0; k < in.n_steps; k++) {
        read_vec(f, in.dphi_ref + NL * k, NL, "dphi_ref");
        read_vec(f, in.tau_ff + NL * k, NL, "tau_ff");
    }
    fclose(f);
    return in;
}

static int joint(const mjModel *m, const char *name) {
    int id = mj_name2id(m, mjOBJ_JOINT, name);
    if (id < 0) die("no such joint in the model", name);
    return id;
}

static struct chain find_chain(const mjModel *m) {
    struct chain c;
    char name[16];
    for (int i = 0; i < NL; i++) {
        snprintf(name, sizeof name, "phi%d", i + 1);
        int jp = joint(m, name);
        snprintf(name, sizeof name, "xi%d", i + 1);
        int jx = joint(m, name);
        c.qadr_phi[i] = m->jnt_qposadr[jp];
        c.dadr_phi[i] = m->jnt_dofadr[jp];
        c.qadr_xi[i] = m->jnt_qposadr[jx];
        c.dadr_xi[i] = m->jnt_dofadr[jx];
    }
    return c;
}

/* One phase; phi at every communication point into traj ((n_steps + 1) x NL). */
static void run_phase(const mjModel *m, mjData *d, const struct chain *c, const struct input *in, int substeps,
                      double *traj, double *phase_s, double *run_s) {
    double t_run = now_s();
    mj_resetData(m, d);
    for (int i = 0; i < NL; i++) {
        d->qpos[c->qadr_phi[i]] = in->phi0[i];
        d->qpos[c->qadr_xi[i]] = in->xi0[i];
        d->qvel[c->dadr_phi[i]] = in->dphi0[i];
        d->qvel[c->dadr_xi[i]] = 0.0;
    }
    mj_forward(m, d);
    double integral[NL] = {0};
    const double h = in->h;
    double t0 = now_s();
    for (int k = 0; k < in->n_steps; k++) {
        const double *row_d = in->dphi_ref + NL * k;
        const double *row_t = in->tau_ff + NL * k;
        double *phi = traj + NL * k;
        for (int i = 0; i < NL; i++) {
            phi[i] = d->qpos[c->qadr_phi[i]];
            double e = row_d[i] - d->qvel[c->dadr_phi[i]];
            integral[i] = integral[i] + e * h;
            d->qfrc_applied[c->dadr_phi[i]] = (row_t[i] + in->kp[i] * e) + in->ki[i] * integral[i];
        }
        for (int s = 0; s < substeps; s++) mj_step(m, d);
    }
    double t1 = now_s();
    for (int i = 0; i < NL; i++) traj[NL * in->n_steps + i] = d->qpos[c->qadr_phi[i]];
    *phase_s = t1 - t0;
    *run_s = t1 - t_run;
}

/* n_steps x substeps mj_step with the inputs held at the first feed-forward row, no controller. */
static double step_only(const mjModel *m, mjData *d, const struct chain *c, const struct input *in,
                        int substeps) {
    mj_resetData(m, d);
    for (int i = 0; i < NL; i++) {
        d->qpos[c->qadr_phi[i]] = in->phi0[i];
        d->qpos[c->qadr_xi[i]] = in->xi0[i];
        d->qfrc_applied[c->dadr_phi[i]] = in->tau_ff[i];
    }
    int n = in->n_steps * substeps;
    double t0 = now_s();
    for (int s = 0; s < n; s++) mj_step(m, d);
    return now_s() - t0;
}

static int cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *v, int n) {
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static double minimum(const double *v, int n) {
    double x = v[0];
    for (int i = 1; i < n; i++)
        if (v[i] < x) x = v[i];
    return x;
}

int main(int argc, char **argv) {
    const char *model_path = NULL, *input_path = NULL, *traj_path = NULL;
    int substeps = 1, reps = 20, n_only = -1;
    for (int a = 1; a < argc; a++) {
        const char *opt = argv[a];
        if (a + 1 >= argc) die("missing value of option", opt);
        const char *val = argv[++a];
        if (!strcmp(opt, "--model"))
            model_path = val;
        else if (!strcmp(opt, "--input"))
            input_path = val;
        else if (!strcmp(opt, "--traj"))
            traj_path = val;
        else if (!strcmp(opt, "--substeps"))
            substeps = atoi(val);
        else if (!strcmp(opt, "--reps"))
            reps = atoi(val);
        else if (!strcmp(opt, "--step-only-reps"))
            n_only = atoi(val);
        else
            die("unknown option", opt);
    }
    if (!model_path || !input_path) die("usage: mujoco_exo5 --model MODEL.xml --input INPUT.txt "
                                        "[--substeps N] [--reps R] [--traj OUT.csv] [--step-only-reps K]", NULL);
    if (substeps < 1 || reps < 1) die("--substeps and --reps must be at least 1", NULL);
    if (n_only < 0) n_only = reps < 3 ? 3 : reps;

    struct input in = read_input(input_path);
    char error[1000] = "";
    mjModel *m = mj_loadXML(model_path, NULL, error, sizeof error);
    if (!m) die("cannot load the model", error);
    mjData *d = mj_makeData(m);
    if (!d) die("mj_makeData failed", NULL);
    struct chain c = find_chain(m);

    double *traj = malloc(sizeof(double) * NL * (size_t)(in.n_steps + 1));
    double *phase = malloc(sizeof(double) * (size_t)reps);
    double *run = malloc(sizeof(double) * (size_t)reps);
    double *only = malloc(sizeof(double) * (size_t)(n_only > 0 ? n_only : 1));
    if (!traj || !phase || !run || !only) die("out of memory", NULL);

    double p, r;
    run_phase(m, d, &c, &in, substeps, traj, &p, &r); /* warm-up, untimed */
    for (int i = 0; i < reps; i++) run_phase(m, d, &c, &in, substeps, traj, &phase[i], &run[i]);
    for (int i = 0; i < n_only; i++) only[i] = step_only(m, d, &c, &in, substeps);

    if (traj_path) {
        /* Of the last timed run (every run is the same computation: mj_resetData restores the state). */
        FILE *f = fopen(traj_path, "w");
        if (!f) die("cannot write the trajectory", traj_path);
        fprintf(f, "time,phi[1],phi[2],phi[3],phi[4],phi[5]\n");
        for (int k = 0; k <= in.n_steps; k++) {
            fprintf(f, "%.17g", k * in.h);
            for (int i = 0; i < NL; i++) fprintf(f, ",%.17g", traj[NL * k + i]);
            fprintf(f, "\n");
        }
        if (fclose(f) != 0) die("cannot write the trajectory", traj_path);
    }

    if (n_only == 0) only[0] = 0.0;
    int n_o = n_only > 0 ? n_only : 1;
    double phase_min = minimum(phase, reps), run_min = minimum(run, reps), only_min = minimum(only, n_o);
    printf("{\"peer\":\"mujoco_c\",\"mujoco\":\"%s\",\"integrator\":%d,\"timestep\":%.17g,\"substeps\":%d,"
           "\"reps\":%d,\"phase_s_median\":%.9e,\"phase_s_min\":%.9e,\"run_s_median\":%.9e,\"run_s_min\":%.9e,"
           "\"step_only_s_median\":%.9e,\"step_only_s_min\":%.9e}\n",
           mj_versionString(), m->opt.integrator, m->opt.timestep, substeps, reps, median(phase, reps),
           phase_min, median(run, reps), run_min, median(only, n_o), only_min);

    free(only);
    free(run);
    free(phase);
    free(traj);
    free(in.dphi_ref);
    free(in.tau_ff);
    mj_deleteData(d);
    mj_deleteModel(m);
    return 0;
}
