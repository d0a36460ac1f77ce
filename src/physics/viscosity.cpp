#include "sph/viscosity.hpp"

#include <algorithm>
#include <cmath>

namespace sph {

void symmetric_eigen(int d, const double *Ain, double *lambda, double *n1) {
  double A[9], V[9];
  for (int i = 0; i < d * d; ++i) A[i] = Ain[i];
  for (int i = 0; i < d; ++i)
    for (int j = 0; j < d; ++j) V[i * d + j] = i == j ? 1.0 : 0.0;
  for (int sweep = 0; sweep < 50 && d > 1; ++sweep) {
    double off = 0, scale = 0;
    for (int i = 0; i < d; ++i)
      for (int j = 0; j < d; ++j) (i == j ? scale : off) += A[i * d + j] * A[i * d + j];
    if (off <= 1e-30 * (scale + off) || off == 0) break;
    for (int p = 0; p < d; ++p)
      for (int q = p + 1; q < d; ++q) {
        const double apq = A[p * d + q];
        if (apq == 0) continue;
        const double theta = 0.5 * (A[q * d + q] - A[p * d + p]) / apq;
        const double t = (theta >= 0 ? 1.0 : -1.0) / (std::fabs(theta) + std::sqrt(theta * theta + 1.0));
        const double c = 1.0 / std::sqrt(t * t + 1.0), s = t * c;
        for (int k = 0; k < d; ++k) { // A <- J^T A J
          const double akp = A[k * d + p], akq = A[k * d + q];
          A[k * d + p] = c * akp - s * akq;
          A[k * d + q] = s * akp + c * akq;
        }
        for (int k = 0; k < d; ++k) {
          const double apk = A[p * d + k], aqk = A[q * d + k];
          A[p * d + k] = c * apk - s * aqk;
          A[q * d + k] = s * apk + c * aqk;
        }
        for (int k = 0; k < d; ++k) {
          const double vkp = V[k * d + p], vkq = V[k * d + q];
          V[k * d + p] = c * vkp - s * vkq;
          V[k * d + q] = s * vkp + c * vkq;
        }
      }
  }
  int order[3] = {0, 1, 2};
  for (int i = 1; i < d; ++i) // insertion sort of the diagonal
    for (int j = i; j > 0 && A[order[j] * d + order[j]] < A[order[j - 1] * d + order[j - 1]]; --j)
      std::swap(order[j], order[j - 1]);
  for (int i = 0; i < d; ++i) lambda[i] = A[order[i] * d + order[i]];
  for (int i = 0; i < d; ++i) n1[i] = V[i * d + order[0]];
}

bool invert_matrix(int d, const double *A, double *B) {
  if (d == 1) {
    if (!(std::fabs(A[0]) > 0)) return false;
    B[0] = 1.0 / A[0];
    return true;
  }
  if (d == 2) {
    const double det = A[0] * A[3] - A[1] * A[2];
    const double scale = std::fabs(A[0] * A[3]) + std::fabs(A[1] * A[2]);
    if (!(std::fabs(det) > 1e-14 * scale)) return false;
    B[0] = A[3] / det, B[1] = -A[1] / det, B[2] = -A[2] / det, B[3] = A[0] / det;
    return true;
  }
  const double c00 = A[4] * A[8] - A[5] * A[7], c01 = A[5] * A[6] - A[3] * A[8], c02 = A[3] * A[7] - A[4] * A[6];
  const double det = A[0] * c00 + A[1] * c01 + A[2] * c02;
  double scale = 0;
  for (int i = 0; i < 9; ++i) scale = std::max(scale, std::fabs(A[i]));
  if (!(std::fabs(det) > 1e-14 * scale * scale * scale)) return false;
  const double inv = 1.0 / det;
  B[0] = c00 * inv, B[3] = c01 * inv, B[6] = c02 * inv;
  B[1] = (A[2] * A[7] - A[1] * A[8]) * inv, B[4] = (A[0] * A[8] - A[2] * A[6]) * inv;
  B[7] = (A[1] * A[6] - A[0] * A[7]) * inv;
  B[2] = (A[1] * A[5] - A[2] * A[4]) * inv, B[5] = (A[2] * A[3] - A[0] * A[5]) * inv;
  B[8] = (A[0] * A[4] - A[1] * A[3]) * inv;
  return true;
}

CompressionIndicator compression_indicator(int d, const double *G, double c, double H, double eps) {
  CompressionIndicator out;
  double E[9] = {}, lambda[3] = {0, 0, 0}, n[3] = {0, 0, 0};
  for (int a = 0; a < d; ++a)
    for (int b = 0; b < d; ++b) E[a * d + b] = 0.5 * (G[a * d + b] + G[b * d + a]);
  symmetric_eigen(d, E, lambda, n);
  double omega = 0;
  if (d == 2) omega = std::fabs(G[2] - G[1]);
  if (d == 3) {
    const double w0 = G[7] - G[5], w1 = G[2] - G[6], w2 = G[3] - G[1];
    omega = std::sqrt(w0 * w0 + w1 * w1 + w2 * w2);
  }
  double others = 0;
  for (int k = 1; k < d; ++k) others += std::fabs(lambda[k]);
  const double l1 = lambda[0];
  out.indicator = -l1 / (others + 0.5 * omega + eps * c / H);
  out.mach = -l1 * H / c;
  for (int a = 0; a < d; ++a) out.n1[a] = n[a];
  return out;
}

double compression_update(const Config &cfg, CompressionState &s, double indicator, double mach, double dt, double c,
                          double H) {
  if (s.on == 0) {
    if (mach > 0 && indicator > cfg.compression_on && mach > cfg.mach_on) s.on = 1, s.off_time = 0;
  } else {
    const bool off = indicator < cfg.compression_off || mach < cfg.mach_off;
    s.off_time = off ? s.off_time + dt : 0.0;
    const double tau_off = H / (cfg.av_decay * c);
    if (s.off_time > tau_off) s.on = 0, s.off_time = 0;
  }
  return cfg.av_alpha_max * s.on;
}

double cullen_dehnen_alpha_loc(int d, const double *G, const double *Ga, double R, double vsig, double H,
                               double alpha_max) {
  double div = 0, tra = 0, gg = 0;
  for (int a = 0; a < d; ++a) {
    div += G[a * d + a];
    tra += Ga[a * d + a];
    for (int b = 0; b < d; ++b) gg += G[a * d + b] * G[b * d + a];
  }
  const double ddiv = tra - gg; // d(div v)/dt = tr(grad a) - grad v : (grad v)^T
  double SS = 0;                // tr(S S^T) of the traceless shear
  for (int a = 0; a < d; ++a)
    for (int b = 0; b < d; ++b) {
      const double sab = 0.5 * (G[a * d + b] + G[b * d + a]) - (a == b ? div / d : 0.0);
      SS += sab * sab;
    }
  const double lim = 2.0 * std::pow(1.0 - R, 4) * div;
  const double xi = lim * lim + SS > 0 ? lim * lim / (lim * lim + SS) : 0.0;
  const double A = xi * std::fmax(-ddiv, 0.0);
  const double HA = H * H * A;
  return HA > 0 ? alpha_max * HA / (vsig * vsig + HA) : 0.0;
}

} // namespace sph
