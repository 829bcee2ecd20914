/* Uses the C interface as a C program would: a model, its parameters, A and
 * S at a state, a launch and its summary. Prints "key value..." lines that
 * capi/tests/it/c_program.rs compares with the same computations in Rust;
 * exits non-zero if a call does not behave as the header says.
 *
 * Usage: launch SPEC_DIR OUT_DIR. SPEC_DIR holds the shipped specs
 * (model-spec/); the summaries of the default launches of `launcher` and
 * `launcher_burst`, built in and from their specs, go to OUT_DIR as
 * <model>_builtin.json and <model>_spec.json. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "launcher.h"

#define CHECK(call)                                                                       \
    do {                                                                                  \
        int status_ = (call);                                                             \
        if (status_ != LAUNCHER_OK) {                                                     \
            fprintf(stderr, "%s:%d: %s -> %d: %s\n", __FILE__, __LINE__, #call, status_,  \
                    launcher_last_error());                                               \
            exit(1);                                                                      \
        }                                                                                 \
    } while (0)

#define EXPECT(cond)                                                       \
    do {                                                                   \
        if (!(cond)) {                                                     \
            fprintf(stderr, "%s:%d: expected %s\n", __FILE__, __LINE__, #cond); \
            exit(1);                                                       \
        }                                                                  \
    } while (0)

static void print_array(const char *key, const double *v, size_t n) {
    printf("%s", key);
    for (size_t i = 0; i < n; i++) printf(" %.17g", v[i]);
    printf("\n");
}

/* Writes the summary of the default launch of `m` to OUT_DIR/<name>.json and
 * prints "launch <name> <t_end> <n_events>". */
static void summarize(launcher_model *m, const char *out_dir, const char *name) {
    launcher_run *run = NULL;
    CHECK(launcher_launch(m, NULL, &run));
    launcher_summary sum;
    CHECK(launcher_run_summary(run, &sum));
    const char *json = NULL;
    CHECK(launcher_run_summary_json(run, &json));
    char path[4096];
    EXPECT(snprintf(path, sizeof path, "%s/%s.json", out_dir, name) < (int)sizeof path);
    FILE *f = fopen(path, "w");
    EXPECT(f != NULL);
    EXPECT(fputs(json, f) >= 0);
    EXPECT(fclose(f) == 0);
    printf("launch %s %.17g %.17g %zu %zu %zu %zu %zu %zu\n", name, sum.t_end, sum.t_transition,
           sum.transition_event, sum.n_rows, sum.n_events, sum.steps, sum.rejected_steps,
           sum.rhs_evaluations);
    for (size_t i = 0; i < sum.n_events; i++) {
        launcher_event e;
        CHECK(launcher_run_event(run, i, &e));
        printf("launch_event %s %s %.17g\n", name, e.name, e.t);
    }
    launcher_run_free(run);
}

/* The text of the file at `path` (malloc'd), or NULL. */
static char *read_file(const char *path) {
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    size_t cap = 1 << 16, len = 0;
    char *buf = malloc(cap);
    while (buf) {
        size_t got = fread(buf + len, 1, cap - len - 1, f);
        len += got;
        if (got == 0) break;
        if (len + 1 == cap) {
            char *bigger = realloc(buf, cap *= 2);
            if (!bigger) free(buf);
            buf = bigger;
        }
    }
    fclose(f);
    if (buf) buf[len] = 0;
    return buf;
}

int main(int argc, char **argv) {
    EXPECT(argc == 3);
    const char *spec_dir = argv[1], *out_dir = argv[2];
    /* The built-in models. */
    int found = 0;
    for (size_t i = 0; i < launcher_model_count(); i++)
        found |= strcmp(launcher_model_name(i), "launcher") == 0;
    EXPECT(found);
    EXPECT(launcher_model_name(launcher_model_count()) == NULL);

    launcher_model *m = NULL;
    CHECK(launcher_model_new("launcher", &m));
    launcher_sizes sz;
    CHECK(launcher_model_sizes(m, &sz));
    printf("sizes %zu %zu %zu %zu %zu\n", sz.n_coordinates, sz.n_outputs, sz.n_parameters,
           sz.n_phases, sz.n_events);
    const size_t n = sz.n_coordinates;
    const char *name = NULL;
    CHECK(launcher_model_name_of(m, LAUNCHER_COORDINATE, n - 1, &name));
    printf("last_coordinate %s\n", name);
    CHECK(launcher_model_name_of(m, LAUNCHER_PHASE, 2, &name));
    printf("phase_2 %s\n", name);

    /* Parameters by name; errors by code and message. */
    CHECK(launcher_model_set_param(m, "b_cil", 2e5));
    double v = 0;
    CHECK(launcher_model_get_param(m, "b_cil", &v));
    printf("b_cil %.17g\n", v);
    EXPECT(launcher_model_set_param(m, "b_cill", 1.0) == LAUNCHER_ERR_UNKNOWN_NAME);
    EXPECT(strstr(launcher_last_error(), "b_cill") != NULL);
    EXPECT(launcher_model_set_param(m, "b_cil", NAN) == LAUNCHER_ERR_INVALID);
    /* A negative mass is refused, with the bound and where it is declared. */
    EXPECT(launcher_model_set_param(m, "m_r", -66) == LAUNCHER_ERR_INVALID);
    printf("m_r_error %s\n", launcher_last_error());
    CHECK(launcher_model_get_param(m, "m_r", &v));
    printf("m_r %.17g\n", v);
    EXPECT(launcher_model_set_param(NULL, "b_cil", 1.0) == LAUNCHER_ERR_NULL);
    EXPECT(launcher_model_get_param(m, "b_cil", NULL) == LAUNCHER_ERR_NULL);
    EXPECT(launcher_model_new("launchr", &m) == LAUNCHER_ERR_UNKNOWN_NAME);
    EXPECT(m != NULL);
    EXPECT(launcher_model_set_phase(m, 7) == LAUNCHER_ERR_INVALID);

    /* A and S at a state of the ramp phase. */
    CHECK(launcher_model_set_phase(m, 1));
    double q[5] = {0.004, -0.01, 0.02, 0.7, 0.03};
    double qd[5] = {0.1, -0.2, 0.05, 12.0, -0.3};
    double a[25], s[5], qdd[5], out[64];
    EXPECT(n == 5 && sz.n_outputs <= 64);
    CHECK(launcher_model_mass_matrix_rhs(m, 0.05, n, q, qd, a, s));
    print_array("A", a, n * n);
    print_array("S", s, n);
    CHECK(launcher_model_accelerations(m, 0.05, n, q, qd, qdd));
    print_array("qdd", qdd, n);
    CHECK(launcher_model_outputs(m, 0.05, n, q, qd, sz.n_outputs, out));
    print_array("outputs", out, sz.n_outputs);
    EXPECT(launcher_model_mass_matrix_rhs(m, 0.05, 4, q, qd, a, s) == LAUNCHER_ERR_LENGTH);
    EXPECT(launcher_model_mass_matrix_rhs(m, 0.05, n, q, NULL, a, s) == LAUNCHER_ERR_NULL);
    EXPECT(launcher_model_outputs(m, 0.05, n, q, qd, 3, out) == LAUNCHER_ERR_LENGTH);

    /* The launch with the default options. */
    launcher_launch_options opts;
    CHECK(launcher_launch_options_default(&opts));
    printf("options %.17g %.17g %.17g %.17g %.17g %zu\n", opts.rtol, opts.atol, opts.output_dt,
           opts.free_time, opts.max_time, opts.max_rows);
    launcher_run *run = NULL;
    /* Runs whose rows would not fit are refused before they start. */
    launcher_launch_options tiny = opts, long_ = opts, few = opts;
    tiny.output_dt = 1e-9;
    long_.free_time = 1e12;
    few.max_rows = 10;
    EXPECT(launcher_launch(m, &tiny, &run) == LAUNCHER_ERR_INVALID && run == NULL);
    printf("rows_error %s\n", launcher_last_error());
    EXPECT(launcher_launch(m, &long_, &run) == LAUNCHER_ERR_INVALID && run == NULL);
    EXPECT(launcher_launch(m, &few, &run) == LAUNCHER_ERR_INVALID && run == NULL);
    EXPECT(strstr(launcher_last_error(), "10 allowed") != NULL);
    CHECK(launcher_launch(m, &opts, &run));
    launcher_summary sum;
    CHECK(launcher_run_summary(run, &sum));
    printf("summary %.17g %.17g %zu %zu %zu\n", sum.t_end, sum.t_transition, sum.transition_event,
           sum.n_rows, sum.n_events);
    for (size_t i = 0; i < sum.n_events; i++) {
        launcher_event e;
        CHECK(launcher_run_event(run, i, &e));
        printf("event %s %.17g %zu %zu\n", e.name, e.t, e.phase_before, e.phase_after);
    }
    EXPECT(launcher_run_event(run, sum.n_events, &(launcher_event){0}) == LAUNCHER_ERR_LENGTH);
    launcher_peak p;
    CHECK(launcher_run_peak(run, "coordinates_from_rest", "z_C", &p));
    printf("peak z_C %.17g %.17g %.17g\n", p.rest, p.peak_abs, p.t_peak);
    CHECK(launcher_run_peak(run, "coordinates_from_rest", "u", &p));
    printf("peak u %.17g %.17g %.17g\n", p.rest, p.peak_abs, p.t_peak);
    CHECK(launcher_run_peak(run, "outputs_from_rest", "load_21", &p));
    printf("peak load_21 %.17g %.17g %.17g\n", p.rest, p.peak_abs, p.t_peak);
    CHECK(launcher_run_peak(run, "rates", "xi", &p));
    printf("peak der(xi) %.17g %.17g %.17g\n", p.rest, p.peak_abs, p.t_peak);
    EXPECT(launcher_run_peak(run, "outputs", "nope", &p) == LAUNCHER_ERR_UNKNOWN_NAME);
    EXPECT(launcher_run_peak(run, "peaks", "u", &p) == LAUNCHER_ERR_UNKNOWN_NAME);

    double *times = malloc(sum.n_rows * sizeof *times);
    double *tip = malloc(sum.n_rows * sizeof *tip);
    EXPECT(times && tip);
    CHECK(launcher_run_times(run, sum.n_rows, times));
    CHECK(launcher_run_series(run, "tip_deflection", sum.n_rows, tip));
    EXPECT(launcher_run_series(run, "tip_deflection", sum.n_rows - 1, tip) == LAUNCHER_ERR_LENGTH);
    double rest[5];
    CHECK(launcher_run_rest(run, n, rest));
    print_array("rest", rest, n);
    /* The peak from the series, in C. */
    double peak = 0, t_peak = 0;
    for (size_t i = 0; i < sum.n_rows; i++) {
        double d = fabs(tip[i] - rest[4]);
        if (d > peak) {
            peak = d;
            t_peak = times[i];
        }
    }
    printf("series_peak_u %.17g %.17g\n", peak, t_peak);
    printf("last_row %.17g %.17g\n", times[sum.n_rows - 1], tip[sum.n_rows - 1]);
    size_t phase = 0;
    CHECK(launcher_model_get_phase(m, &phase));
    printf("phase_after_run %zu\n", phase);

    /* A spec derived at run time, with no code generated: a mass on a
     * spring and a dashpot, m x'' = -k x - c x'. */
    static const char spec[] =
        "[model]\ndescription = \"mass on a spring\"\n"
        "[parameters]\nm = { value = 2.0 }\nk = { value = 50.0 }\nc = { value = 0.3 }\n"
        "[coordinates]\nx = { range = [-1.0, 1.0], rate_range = [-2.0, 2.0] }\n"
        "[[frame]]\nname = \"slider\"\nparent = \"ground\"\norigin = [\"x\", \"0\", \"0\"]\n"
        "[[body]]\nname = \"mass\"\nframe = \"slider\"\nmass = \"m\"\n"
        "[[spring]]\nname = \"spring\"\nstiffness = \"k\"\ndeflection = \"x\"\n"
        "[[damper]]\nname = \"dashpot\"\ncoefficient = \"c\"\ndeflection = \"x\"\n";
    launcher_model *sm = NULL;
    CHECK(launcher_model_from_spec(spec, "spring.toml", &sm));
    launcher_sizes ss;
    CHECK(launcher_model_sizes(sm, &ss));
    EXPECT(ss.n_coordinates == 1 && ss.n_parameters == 3);
    CHECK(launcher_model_set_param(sm, "k", 80.0));
    const double sq[1] = {0.1}, sqd[1] = {0.5};
    double sa[1], ssv[1];
    CHECK(launcher_model_mass_matrix_rhs(sm, 0.0, 1, sq, sqd, sa, ssv));
    print_array("spec_A", sa, 1);
    print_array("spec_S", ssv, 1);
    launcher_model_free(sm);
    sm = NULL;
    EXPECT(launcher_model_from_spec("[parameters]\nm = { value = }\n", "bad.toml", &sm) ==
           LAUNCHER_ERR_INVALID);
    EXPECT(sm == NULL);
    printf("spec_error %s\n",
           strstr(launcher_last_error(), "bad.toml:2:") != NULL ? "located" : "unlocated");
    EXPECT(launcher_model_from_spec(NULL, "x.toml", &sm) == LAUNCHER_ERR_NULL);

    free(times);
    free(tip);
    launcher_run_free(run);
    launcher_model_free(m);

    /* Every door's launch: `launcher` and `launcher_burst`, built in and from
     * their specs (the text, and the file by its path). */
    static const char *const names[2] = {"launcher", "launcher_burst"};
    for (int k = 0; k < 2; k++) {
        char path[4096], out[256], label[256];
        EXPECT(snprintf(path, sizeof path, "%s/%s.toml", spec_dir, names[k]) < (int)sizeof path);
        snprintf(label, sizeof label, "model-spec/%s.toml", names[k]);
        launcher_model *b = NULL, *t = NULL, *p = NULL;
        CHECK(launcher_model_new(names[k], &b));
        snprintf(out, sizeof out, "%s_builtin", names[k]);
        summarize(b, out_dir, out);
        char *text = read_file(path);
        EXPECT(text != NULL);
        CHECK(launcher_model_from_spec(text, label, &t));
        free(text);
        snprintf(out, sizeof out, "%s_spec", names[k]);
        summarize(t, out_dir, out);
        CHECK(launcher_model_new(path, &p));
        snprintf(out, sizeof out, "%s_path", names[k]);
        summarize(p, out_dir, out);
        launcher_model_free(b);
        launcher_model_free(t);
        launcher_model_free(p);
    }
    launcher_run_free(NULL);
    launcher_model_free(NULL);
    printf("done\n");
    return 0;
}
