/*
 * casadi_call.h -- calling a function that pus6.codegen generated with CasADi.
 *
 * A generated function `f` has the signature
 *     int f(const double **arg, double **res, long long *iw, double *w, int mem);
 * and `f_work` reports the sizes of the arrays it needs. PUS6_CALL(f, in, out) passes the
 * arrays of input and output pointers `in` and `out`, with work arrays on the stack; it
 * evaluates to 0 on success. No allocation, no global state: instances stay independent.
 */
#ifndef PUS6_CASADI_CALL_H
#define PUS6_CASADI_CALL_H

#define PUS6_MAX_ARGS 32
#define PUS6_MAX_WORK 1024

typedef int (*pus6_generated)(const double **arg, double **res, long long *iw, double *w, int mem);
typedef int (*pus6_generated_work)(long long *sz_arg, long long *sz_res, long long *sz_iw, long long *sz_w);

static int pus6_call(pus6_generated f, pus6_generated_work work, const double *const *in, int n_in,
                     double *const *out, int n_out) {
    const double *arg[PUS6_MAX_ARGS];
    double *res[PUS6_MAX_ARGS];
    long long iw[PUS6_MAX_WORK];
    double w[PUS6_MAX_WORK];
    long long sz_arg, sz_res, sz_iw, sz_w;
    int k;
    work(&sz_arg, &sz_res, &sz_iw, &sz_w);
    if (sz_arg > PUS6_MAX_ARGS || sz_res > PUS6_MAX_ARGS || sz_iw > PUS6_MAX_WORK || sz_w > PUS6_MAX_WORK) return -1;
    for (k = 0; k < PUS6_MAX_ARGS; k++) {
        arg[k] = k < n_in ? in[k] : 0;
        res[k] = k < n_out ? out[k] : 0;
    }
    return f(arg, res, iw, w, 0);
}

/* PUS6_CALL(f, in, out): `in` and `out` are arrays of pointers declared at the call site. */
#define PUS6_CALL(f, in, out) \
    pus6_call(f, f##_work, in, (int)(sizeof(in) / sizeof((in)[0])), out, (int)(sizeof(out) / sizeof((out)[0])))

#endif
