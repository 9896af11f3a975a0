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

#define PUS6_MAX_ARGS 48
#define PUS6_MAX_WORK 1024
/* pus6's generated functions need no integer work (sz_iw = 0); a few slots are kept for one that would. A smaller
 * frame than PUS6_MAX_WORK's keeps the stack of a call within fewer cache lines and pages. */
#define PUS6_MAX_IWORK 16

typedef int (*pus6_generated)(const double **arg, double **res, long long *iw, double *w, int mem);
typedef int (*pus6_generated_work)(long long *sz_arg, long long *sz_res, long long *sz_iw, long long *sz_w);

static int pus6_call(pus6_generated f, pus6_generated_work work, const double *const *in, int n_in,
                     double *const *out, int n_out) {
    const double *arg[PUS6_MAX_ARGS];
    double *res[PUS6_MAX_ARGS];
    long long iw[PUS6_MAX_IWORK];
    double w[PUS6_MAX_WORK];
    long long sz_arg, sz_res, sz_iw, sz_w;
    int k;
    work(&sz_arg, &sz_res, &sz_iw, &sz_w);
    if (sz_arg > PUS6_MAX_ARGS || sz_res > PUS6_MAX_ARGS || sz_iw > PUS6_MAX_IWORK || sz_w > PUS6_MAX_WORK ||
        n_in > sz_arg || n_out > sz_res)
        return -1;
    /* Slots beyond the function's own inputs and outputs are scratch space of the generated code
     * (it writes them before it reads them): only the first n_in and n_out are set. */
    for (k = 0; k < n_in; k++) arg[k] = in[k];
    for (k = 0; k < n_out; k++) res[k] = out[k];
    return f(arg, res, iw, w, 0);
}

/* PUS6_CALL(f, in, out): `in` and `out` are arrays of pointers declared at the call site. */
#define PUS6_CALL(f, in, out) \
    pus6_call(f, f##_work, in, (int)(sizeof(in) / sizeof((in)[0])), out, (int)(sizeof(out) / sizeof((out)[0])))

#endif
