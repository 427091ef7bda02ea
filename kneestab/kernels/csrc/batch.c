/* Batch drivers for the generated kernels (compiled into the same library).
 *
 * ks_blocks runs a kernel's vector form (<name>_block, derivations/simd_c.py) on blocks of
 * samples, optionally in sets with constant inputs of their own; ks_batch, the scalar path
 * (prepare, and every kernel where the compiler had no vector types), evaluates a
 * CasADi-generated function f(sample[n_sample], fixed_1, ..., fixed_k) -> out[n_out]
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
#define KS_MAX_THREADS 64

/* what a thread reports: the first member of every job, so that ks_parallel reads it */
typedef struct {
  long long nan_count;
  int status;
} ks_tally;

/* Runs run(job t) for t < n_threads, job 0 in this thread and the others on threads of their
 * own (in this thread if one cannot start). Returns the first non-zero status; *nan_count
 * receives the sum of the jobs' counts. */
static int ks_parallel(void *(*run)(void *), void *jobs, size_t size, int n_threads,
                       long long *nan_count) {
  pthread_t threads[KS_MAX_THREADS];
  int started[KS_MAX_THREADS] = {0};
  char *job = (char *)jobs;
  for (int t = 1; t < n_threads; ++t)
    started[t] = pthread_create(&threads[t], NULL, run, job + t * size) == 0;
  run(job);
  for (int t = 1; t < n_threads; ++t) {
    if (started[t]) {
      pthread_join(threads[t], NULL);
    } else {
      run(job + t * size); /* thread creation failed: do its share here */
    }
  }
  int status = 0;
  *nan_count = 0;
  for (int t = 0; t < n_threads; ++t) {
    const ks_tally *tally = (const ks_tally *)(job + t * size);
    if (!status) status = tally->status;
    *nan_count += tally->nan_count;
  }
  return status;
}

/* threads for n samples: at least 1, at most KS_MAX_THREADS and n */
static int ks_clamp_threads(int n_threads, long long n) {
  if (n_threads < 1) n_threads = 1;
  if (n_threads > KS_MAX_THREADS) n_threads = KS_MAX_THREADS;
  if ((long long)n_threads > n) n_threads = n > 0 ? (int)n : 1;
  return n_threads;
}

typedef struct {
  ks_tally tally;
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
} ks_job;

static void *ks_run(void *arg) {
  ks_job *job = (ks_job *)arg;
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  double in[KS_MAX_FIELDS], res_buf[KS_MAX_FIELDS];
  job->tally.status = job->work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  if (job->tally.status) return NULL;
  const double **argv = calloc((size_t)sz_arg, sizeof(double *));
  double **resv = calloc((size_t)sz_res, sizeof(double *));
  casadi_int *iw = malloc((size_t)(sz_iw > 0 ? sz_iw : 1) * sizeof(casadi_int));
  double *w = malloc((size_t)(sz_w > 0 ? sz_w : 1) * sizeof(double));
  if (!argv || !resv || !iw || !w) {
    job->tally.status = -1;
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
    job->tally.status = status;
    job->tally.nan_count = nans;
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
  n_threads = ks_clamp_threads(n_threads, n);
  ks_job jobs[KS_MAX_THREADS];
  for (int t = 0; t < n_threads; ++t) {
    ks_job job = {{0, 0}, f, work, fields, strides, n_sample, fixed, n_fixed, out, n_out, n,
                  n * t / n_threads, n * (t + 1) / n_threads};
    jobs[t] = job;
  }
  return ks_parallel(ks_run, jobs, sizeof(ks_job), n_threads, nan_count);
}

/* ---- block functions (generated by derivations/simd_c.py): vectors of samples ---- */

typedef void (*ks_block_t)(const double *const *x, const double *const *fixed, double *y,
                           long long ld, int n, long long *non_finite);

/* samples per call of a block function: long enough to amortise splatting the fixed inputs,
 * short enough for the broadcast buffers to stay in L1 */
#define KS_BLOCK 256

typedef struct {
  ks_tally tally;
  ks_block_t f;
  const double *const *fields;
  const long long *periods;
  int n_sample;
  const double *const *fixed;
  const long long *fixed_steps;
  int n_fixed;
  double *out;
  long long n, per_set, begin, end;
} ks_block_job;

static void *ks_run_blocks(void *arg) {
  ks_block_job *job = (ks_block_job *)arg;
  const int n_sample = job->n_sample, n_fixed = job->n_fixed;
  double *bcast = malloc((size_t)(n_sample > 0 ? n_sample : 1) * KS_BLOCK * sizeof(double));
  if (!bcast) {
    job->tally.status = -1;
    return NULL;
  }
  const double *x[KS_MAX_FIELDS], *fixed[KS_MAX_FIXED];
  for (int j = 0; j < n_sample; ++j)
    if (job->periods[j] == 1)
      for (int l = 0; l < KS_BLOCK; ++l) bcast[j * KS_BLOCK + l] = job->fields[j][0];
  long long nans = 0;
  for (long long i = job->begin; i < job->end;) {
    const long long set = i / job->per_set, set_end = (set + 1) * job->per_set;
    long long stop = i + KS_BLOCK;
    if (stop > job->end) stop = job->end;
    if (stop > set_end) stop = set_end;
    for (int j = 0; j < n_sample; ++j)
      x[j] = job->periods[j] == 1 ? bcast + j * KS_BLOCK
                                  : job->fields[j] + i % job->periods[j];
    for (int k = 0; k < n_fixed; ++k) fixed[k] = job->fixed[k] + set * job->fixed_steps[k];
    job->f(x, fixed, job->out + i, job->n, (int)(stop - i), &nans);
    i = stop;
  }
  job->tally.nan_count = nans;
  job->tally.status = 0;
  free(bcast);
  return NULL;
}

/* Evaluates a block function on n samples, on n_threads threads. The samples form sets of
 * per_set consecutive samples (one set: per_set = n). Field j of sample i is
 * fields[j][i % periods[j]], with periods[j] 1 (one value for all), per_set (the same
 * trajectory in every set) or n; fixed input k of the set s is fixed[k] + s * fixed_steps[k]
 * (step 0: the same for every set). Output field j of sample i goes to out[j*n + i]. Returns
 * 0, -2 on bad arguments or -1 on allocation failure; *nan_count receives the number of
 * non-finite outputs. */
int ks_blocks(ks_block_t f, const double *const *fields, const long long *periods,
              int n_sample, const double *const *fixed, const long long *fixed_steps,
              int n_fixed, double *out, long long n, long long per_set, int n_threads,
              long long *nan_count) {
  *nan_count = 0;
  if (!f || n < 0 || n_sample < 0 || n_sample > KS_MAX_FIELDS || n_fixed < 0 ||
      n_fixed > KS_MAX_FIXED || per_set < 1 || (n > 0 && n % per_set))
    return -2;
  for (int j = 0; j < n_sample; ++j)
    if (periods[j] != 1 && periods[j] != per_set && periods[j] != n) return -2;
  if (n == 0) return 0;
  n_threads = ks_clamp_threads(n_threads, n);
  ks_block_job jobs[KS_MAX_THREADS];
  for (int t = 0; t < n_threads; ++t) {
    ks_block_job job = {{0, 0}, f, fields, periods, n_sample, fixed, fixed_steps, n_fixed, out,
                        n, per_set, n * t / n_threads, n * (t + 1) / n_threads};
    jobs[t] = job;
  }
  return ks_parallel(ks_run_blocks, jobs, sizeof(ks_block_job), n_threads, nan_count);
}

int ks_abi_version(void) { return 3; }
