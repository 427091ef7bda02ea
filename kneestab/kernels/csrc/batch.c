/* Batch driver for the generated per-sample kernels (compiled into the same library).
 *
 * Evaluates a CasADi-generated function f(sample[n_sample], fixed_1, ..., fixed_k) -> out[n_out]
 * for n samples. Field j of sample i is fields[j][i * strides[j]] (stride 0 broadcasts one
 * value, so constant inputs need no array); output field j of sample i goes to out[j*n + i].
 * Non-finite outputs (NaN or +-inf) are counted, so the caller inspects them only when
 * there are any.
 * Threads split the samples; each has its own work arrays, and the generated code of an SX
 * function is reentrant (it only touches the work arrays it is given).
 */
#include <pthread.h>
#include <stdlib.h>

#ifndef casadi_int
#define casadi_int long long int /* CasADi's default (a different width segfaulted) */
#endif

typedef int (*ks_eval_t)(const double **arg, double **res, casadi_int *iw, double *w, int mem);
typedef int (*ks_work_t)(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw,
                         casadi_int *sz_w);

#define KS_MAX_FIXED 8
#define KS_MAX_FIELDS 256

typedef struct {
  ks_eval_t f;
  ks_work_t work;
  const double *const *fields;
  const long long *strides;
  int n_sample;
  const double *const *fixed;
  int n_fixed;
  double *out;
  int n_out;
  long long n, begin, end;
  long long nan_count;
  int status;
} ks_job;

static void *ks_run(void *arg) {
  ks_job *job = (ks_job *)arg;
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  double in[KS_MAX_FIELDS], res_buf[KS_MAX_FIELDS];
  job->status = job->work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  if (job->status) return NULL;
  const double **argv = calloc((size_t)sz_arg, sizeof(double *));
  double **resv = calloc((size_t)sz_res, sizeof(double *));
  casadi_int *iw = malloc((size_t)(sz_iw > 0 ? sz_iw : 1) * sizeof(casadi_int));
  double *w = malloc((size_t)(sz_w > 0 ? sz_w : 1) * sizeof(double));
  if (!argv || !resv || !iw || !w) {
    job->status = -1;
  } else {
    argv[0] = in;
    for (int k = 0; k < job->n_fixed; ++k) argv[k + 1] = job->fixed[k];
    resv[0] = res_buf;
    /* local copies: the output stores could otherwise alias the job's fields */
    const int n_sample = job->n_sample, n_out = job->n_out;
    const long long n = job->n;
    const double *field[KS_MAX_FIELDS];
    long long stride[KS_MAX_FIELDS];
    for (int j = 0; j < n_sample; ++j) {
      field[j] = job->fields[j];
      stride[j] = job->strides[j];
    }
    double *const out = job->out;
    const ks_eval_t f = job->f;
    long long nans = 0;
    int status = 0;
    for (long long i = job->begin; i < job->end && !status; ++i) {
      for (int j = 0; j < n_sample; ++j) in[j] = field[j][i * stride[j]];
      status = f(argv, resv, iw, w, 0);
      for (int j = 0; j < n_out; ++j) {
        const double y = res_buf[j];
        out[j * n + i] = y;
        nans += (y - y) != 0.0;  /* NaN or +-inf: y - y is NaN */
      }
    }
    job->status = status;
    job->nan_count = nans;
  }
  free(argv);
  free(resv);
  free(iw);
  free(w);
  return NULL;
}

/* Returns 0 on success, -2 on bad arguments, -1 on allocation failure, else the kernel's code;
 * *nan_count receives the number of non-finite (NaN or +-inf) outputs. */
int ks_batch(ks_eval_t f, ks_work_t work, const double *const *fields, const long long *strides,
             int n_sample, const double *const *fixed, int n_fixed, double *out, int n_out,
             long long n, int n_threads, long long *nan_count) {
  *nan_count = 0;
  if (!f || !work || n < 0 || n_sample < 0 || n_sample > KS_MAX_FIELDS || n_out < 1 ||
      n_out > KS_MAX_FIELDS || n_fixed < 0 || n_fixed > KS_MAX_FIXED)
    return -2;
  if (n_threads < 1) n_threads = 1;
  if (n_threads > 64) n_threads = 64;
  if ((long long)n_threads > n) n_threads = n > 0 ? (int)n : 1;
  ks_job jobs[64];
  pthread_t threads[64];
  int started[64] = {0};
  for (int t = 0; t < n_threads; ++t) {
    ks_job job = {f, work, fields, strides, n_sample, fixed, n_fixed, out, n_out, n,
                  n * t / n_threads, n * (t + 1) / n_threads, 0, 0};
    jobs[t] = job;
  }
  for (int t = 1; t < n_threads; ++t)
    started[t] = pthread_create(&threads[t], NULL, ks_run, &jobs[t]) == 0;
  ks_run(&jobs[0]);
  int status = jobs[0].status;
  *nan_count = jobs[0].nan_count;
  for (int t = 1; t < n_threads; ++t) {
    if (started[t]) {
      pthread_join(threads[t], NULL);
    } else {
      ks_run(&jobs[t]); /* thread creation failed: do its share here */
    }
    if (!status) status = jobs[t].status;
    *nan_count += jobs[t].nan_count;
  }
  return status;
}

int ks_abi_version(void) { return 2; }
