/* A plain, hand-written scalar C loop of the hinge-knee / monoarticular-flexor kernel.
 *
 * The benchmark's "plain C loop" contender (one core, no threads, no SIMD pragmas): the
 * same formulas as bench/handwritten_numpy.py, minimal-activation mode, writing the same
 * 33 outputs field-major (out[j*n + i], order of OUTPUTS in handwritten_numpy.py) so the
 * memory traffic matches the generated kernel's. Parameter-only constants (Hill constants,
 * beta of the straight knee, optimum path lengths) come precomputed in `c` (layout: enum
 * below, mirrored by CONSTANTS in bench/plain_c.py).
 *
 * Build: gcc -O2 -fPIC -shared plain_c.c -o plain_c.so -lm
 */
#include <math.h>

enum {
  LO, LU, KO, KU, R, KOF, KUF, MASS, MARGIN,
  LMIN_E, LOPT_E, DLOPT_E, LMAX_E, LMIN_F, LOPT_F, DLOPT_F, LMAX_F,
  A_E, B_E, C_E, AECC_E, BECC_E, CECC_E, A_F, B_F, C_F, AECC_F, BECC_F, CECC_F,
  BETA_STRAIGHT, LPATH_OPT_E, LPATH_OPT_F, N_CONSTANTS
};
#define N_OUT 33

int ks_plain_n_constants(void) { return N_CONSTANTS; }
int ks_plain_n_out(void) { return N_OUT; }

/* Trapezoidal force-length relation (Eq. 8); *slope = d fl / d l. */
static inline double force_length(double l, double lmin, double lopt, double dlopt,
                                  double lmax, double *slope) {
  const double lminus = lopt - 0.5 * dlopt, lplus = lopt + 0.5 * dlopt;
  if (l < lmin || l >= lmax) { *slope = 0.0; return 0.0; }
  if (l < lminus) { *slope = 1.0 / (lminus - lmin); return (l - lmin) * *slope; }
  if (l <= lplus) { *slope = 0.0; return 1.0; }
  *slope = -1.0 / (lmax - lplus);
  return (l - lmax) * *slope;
}

/* Hill force-velocity (Eq. 6 for v >= 0, Eq. 7 for v < 0); *slope = d fH / d v. */
static inline double force_velocity(double v, double a, double b, double c, double A,
                                    double B, double C, double *slope) {
  if (v >= 0) {
    const double q = c / (v + b);
    *slope = -q / (v + b);
    return q - a;
  }
  const double q = C / (B - v);
  *slope = -q / (B - v);
  return A - q;
}

void ks_plain(const double *X_in, const double *V_in, const double *FG_in, const double *c,
              double *out, long long n) {
  const double lo = c[LO], lu = c[LU], ko = c[KO], ku = c[KU], r = c[R];
  const double lolu = lo * lu, lsq = lo * lo + lu * lu, ko2 = ko * ko, ku2 = ku * ku;
  const double gf0 = c[KOF] * c[KUF] / lolu, f2 = c[KOF] * c[KOF] + c[KUF] * c[KUF];
  const double f2kk = 2 * c[KOF] * c[KUF], m = c[MASS], k = c[MARGIN];
  const double chord = c[BETA_STRAIGHT] / M_PI;
  for (long long i = 0; i < n; ++i) {
    const double X = X_in[i], V = V_in[i], FG = FG_in[i];
    /* knee angle from X; patella angle by 3 Newton steps from the chord guess */
    const double alpha = acos((lsq - X * X) / (2 * lolu));
    double beta = chord * alpha;
    for (int it = 0; it < 3; ++it) {
      const double rs = r * sin(beta), rc = r * cos(beta);
      const double wo = sqrt(ko2 - rs * rs), wu = sqrt(ku2 - rs * rs);
      const double res = 2 * beta + asin(rs / ko) + asin(rs / ku) - alpha;
      beta -= res / (2 + rc / wo + rc / wu);
    }
    const double sb = sin(beta), cb = cos(beta), rs = r * sb, rc = r * cb;
    const double wo = sqrt(ko2 - rs * rs), wu = sqrt(ku2 - rs * rs);
    const double alpha_b = 2 * beta + asin(rs / ko) + asin(rs / ku);
    const double dalpha = 2 + rc / wo + rc / wu;
    const double X_b = sqrt(lsq - 2 * lolu * cos(alpha_b));
    const double sa = sin(alpha), ca = cos(alpha);

    /* geometric functions (Eq. 3-4) and their X-derivatives */
    const double Xa = lolu * sa / X, Xaa = (lolu * ca - Xa * Xa) / X;
    const double Ge = rs / Xa;
    const double dGe = (rc / dalpha * Xa - rs * Xaa) / (Xa * Xa * Xa);
    const double lf = sqrt(f2 - f2kk * ca);
    const double Gf = gf0 * X / lf;
    const double dGf = gf0 / lf * (1 - X * Gf / lf);

    /* muscles */
    const double lme = c[LOPT_E] + 2 * rc + wo + wu - c[LPATH_OPT_E];
    const double lmf = c[LOPT_F] + lf - c[LPATH_OPT_F];
    const double vme = Ge * V, vmf = -Gf * V;
    double dfle, dflf, dfHe, dfHf;
    const double fle = force_length(lme, c[LMIN_E], c[LOPT_E], c[DLOPT_E], c[LMAX_E], &dfle);
    const double flf = force_length(lmf, c[LMIN_F], c[LOPT_F], c[DLOPT_F], c[LMAX_F], &dflf);
    const double fHe = force_velocity(vme, c[A_E], c[B_E], c[C_E], c[AECC_E], c[BECC_E],
                                      c[CECC_E], &dfHe);
    const double fHf = force_velocity(vmf, c[A_F], c[B_F], c[C_F], c[AECC_F], c[BECC_F],
                                      c[CECC_F], &dfHf);
    const double fme = fle * fHe, fmf = flf * fHf;
    const double S = dGe * fme + Ge * (-dfle * Ge * fHe + fle * dfHe * dGe * V);
    const double B = dGf * fmf + Gf * (dflf * Gf * fHf - flf * dfHf * dGf * V);
    const double cas = S > 0 ? (B > 0 ? 1 : 3) : (B > 0 ? 2 : 4);

    /* minimal activations (Eq. 15-16 with the stiffness margin k) */
    const double ext_gain = Ge * fme, flex_gain = Gf * fmf;
    const int has_extensor = ext_gain > 0;
    const double Ee_alone = has_extensor ? FG / ext_gain : NAN;
    const double B_safe = B > 0 ? B : 1.0;
    const double den = ext_gain - flex_gain * S / B_safe;
    const int coactivate = B > 0 && Ee_alone * S + k > 0 && den > 0;
    double Ee = Ee_alone, Ef = 0.0;
    if (coactivate) {
      Ee = (FG + flex_gain * k / B_safe) / den;
      Ef = (Ee * S + k) / B_safe;
    }
    const int admissible = coactivate || Ee_alone * S + k <= 0;

    /* linearised dynamics and eigenvalues (cancellation-free) */
    const double a1 = (Ee * Ge * Ge * fle * dfHe + Ef * Gf * Gf * flf * dfHf) / m;
    const double a2 = (Ee * S - Ef * B) / m;
    const double disc = 0.25 * a1 * a1 + a2, root = sqrt(fmax(disc, 0.0));
    const double far = a1 > 0 ? 0.5 * a1 + root : 0.5 * a1 - root;
    double e1r, e1i = 0.0, e2r;
    if (disc >= 0) {
      const double near = far != 0 ? -a2 / far : 0.0;
      e1r = fmax(far, near);
      e2r = fmin(far, near);
    } else {
      e1r = e2r = 0.5 * a1;
      e1i = sqrt(fmax(-disc, 0.0));
    }
    const int in_unit = Ee >= 0 && Ee <= 1 && Ef >= 0 && Ef <= 1;

    double *o = out + i;
#define PUT(j, value) o[(long long)(j) * n] = (value)
    PUT(0, beta); PUT(1, alpha_b); PUT(2, M_PI - alpha_b); PUT(3, X_b - X);
    PUT(4, Ge); PUT(5, Gf); PUT(6, dGe); PUT(7, dGf); PUT(8, lme); PUT(9, lmf);
    PUT(10, vme); PUT(11, vmf); PUT(12, fle); PUT(13, flf); PUT(14, fHe); PUT(15, fHf);
    PUT(16, fme); PUT(17, fmf); PUT(18, S); PUT(19, B); PUT(20, cas); PUT(21, Ee);
    PUT(22, Ef); PUT(23, a1); PUT(24, a2); PUT(25, has_extensor); PUT(26, e1r);
    PUT(27, e1i); PUT(28, e2r); PUT(29, -e1i);
    PUT(30, has_extensor && in_unit && admissible); PUT(31, a1 < 0 && a2 < 0);
    PUT(32, Ge * Ee * fme - Gf * Ef * fmf);
#undef PUT
  }
}
