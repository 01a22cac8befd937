// linalg.cpp — the Eigen translation unit behind prs_linalg.h.
//
// Row-major maps over caller memory in, plain arrays out. Every entry point
// catches exceptions (Eigen may throw std::bad_alloc) so that no C++ error
// crosses into C, and checks the decomposition's own success flag.
#include "prs_linalg.h"

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <unsupported/Eigen/MatrixFunctions>

#include <cmath>
#include <cstdio>
#include <exception>

namespace {

using RMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using CMat = Eigen::Matrix<std::complex<double>, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using CMap = Eigen::Map<const RMat>;
using Map = Eigen::Map<RMat>;

int fail(char *msg, size_t len, const char *what) {
  if (msg && len) std::snprintf(msg, len, "%s", what);
  return -1;
}

bool finite(const RMat &A) { return A.allFinite(); }

}  // namespace

extern "C" int prs_la_lstsq(int m, int n, int k, const double *A, const double *b,
                            double *x, int *rank, double *cond, char *msg, size_t msglen) {
  try {
    if (m <= 0 || n <= 0 || k <= 0) return fail(msg, msglen, "lstsq: empty matrix");
    RMat Am = CMap(A, m, n), bm = CMap(b, m, k);
    if (!finite(Am) || !finite(bm)) return fail(msg, msglen, "lstsq: matrix has NaN or Inf");
    Eigen::ColPivHouseholderQR<RMat> qr(Am);
    Map(x, n, k) = qr.solve(bm);
    if (rank) *rank = (int)qr.rank();
    if (cond) {
      Eigen::JacobiSVD<RMat> svd(Am);
      const auto &sv = svd.singularValues();
      double smin = sv(sv.size() - 1);
      *cond = smin > 0 ? sv(0) / smin : INFINITY;
    }
    return 0;
  } catch (const std::exception &e) {
    return fail(msg, msglen, e.what());
  }
}

extern "C" int prs_la_svd(int m, int n, const double *A, double *sv, char *msg, size_t msglen) {
  try {
    if (m <= 0 || n <= 0) return fail(msg, msglen, "svd: empty matrix");
    RMat Am = CMap(A, m, n);
    if (!finite(Am)) return fail(msg, msglen, "svd: matrix has NaN or Inf");
    Eigen::JacobiSVD<RMat> svd(Am);
    const auto &s = svd.singularValues();
    for (int i = 0; i < s.size(); i++) sv[i] = s(i);
    return 0;
  } catch (const std::exception &e) {
    return fail(msg, msglen, e.what());
  }
}

extern "C" int prs_la_symeig3(const double A[9], double lambda[3]) {
  Eigen::Matrix3d M = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(A);
  if (!M.allFinite()) return -1;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(M, Eigen::EigenvaluesOnly);
  if (es.info() != Eigen::Success) return -1;
  for (int i = 0; i < 3; i++) lambda[i] = es.eigenvalues()(i);
  return 0;
}

extern "C" int prs_la_gsymeig(int n, const double *K, const double *M, double *lambda, double *V,
                              char *msg, size_t msglen) {
  try {
    if (n <= 0) return fail(msg, msglen, "gsymeig: empty matrix");
    RMat Km = CMap(K, n, n), Mm = CMap(M, n, n);
    if (!finite(Km) || !finite(Mm)) return fail(msg, msglen, "gsymeig: matrix has NaN or Inf");
    // Symmetrise: both come from sums of products that are symmetric only up
    // to rounding.
    RMat Ks = 0.5 * (Km + Km.transpose()), Ms = 0.5 * (Mm + Mm.transpose());
    Eigen::LLT<RMat> llt(Ms);
    if (llt.info() != Eigen::Success) return fail(msg, msglen, "gsymeig: mass matrix is not positive definite");
    Eigen::GeneralizedSelfAdjointEigenSolver<RMat> es(Ks, Ms);
    if (es.info() != Eigen::Success) return fail(msg, msglen, "gsymeig: eigensolver did not converge");
    for (int i = 0; i < n; i++) lambda[i] = es.eigenvalues()(i);
    Map(V, n, n) = es.eigenvectors();
    return 0;
  } catch (const std::exception &e) {
    return fail(msg, msglen, e.what());
  }
}

extern "C" int prs_la_solve(int n, int k, const double *A, const double *b, double *x, char *msg,
                            size_t msglen) {
  try {
    if (n <= 0 || k <= 0) return fail(msg, msglen, "solve: empty matrix");
    RMat Am = CMap(A, n, n), bm = CMap(b, n, k);
    if (!finite(Am) || !finite(bm)) return fail(msg, msglen, "solve: matrix has NaN or Inf");
    Eigen::FullPivLU<RMat> lu(Am);
    if (!lu.isInvertible()) return fail(msg, msglen, "solve: matrix is singular");
    Map(x, n, k) = lu.solve(bm);
    return 0;
  } catch (const std::exception &e) {
    return fail(msg, msglen, e.what());
  }
}

extern "C" int prs_la_expm(int n, const double *A, double *E, char *msg, size_t msglen) {
  try {
    if (n <= 0) return fail(msg, msglen, "expm: empty matrix");
    RMat Am = CMap(A, n, n);
    if (!finite(Am)) return fail(msg, msglen, "expm: matrix has NaN or Inf");
    RMat Em = Am.exp();
    if (!finite(Em)) return fail(msg, msglen, "expm: result overflows");
    Map(E, n, n) = Em;
    return 0;
  } catch (const std::exception &e) {
    return fail(msg, msglen, e.what());
  }
}

extern "C" int prs_la_csolve(int n, int k, const double *Are, const double *Aim, const double *bre,
                             const double *bim, double *xre, double *xim, char *msg, size_t msglen) {
  try {
    if (n <= 0 || k <= 0) return fail(msg, msglen, "csolve: empty matrix");
    CMat A(n, n), b(n, k);
    for (int i = 0; i < n * n; i++) A.data()[i] = {Are[i], Aim ? Aim[i] : 0.0};
    for (int i = 0; i < n * k; i++) b.data()[i] = {bre[i], bim ? bim[i] : 0.0};
    if (!A.allFinite() || !b.allFinite()) return fail(msg, msglen, "csolve: matrix has NaN or Inf");
    Eigen::FullPivLU<CMat> lu(A);
    if (!lu.isInvertible()) return fail(msg, msglen, "csolve: matrix is singular");
    CMat x = lu.solve(b);
    for (int i = 0; i < n * k; i++) {
      xre[i] = x.data()[i].real();
      if (xim) xim[i] = x.data()[i].imag();
    }
    return 0;
  } catch (const std::exception &e) {
    return fail(msg, msglen, e.what());
  }
}

extern "C" int prs_la_eig(int n, const double *A, double *re, double *im, char *msg, size_t msglen) {
  try {
    if (n <= 0) return fail(msg, msglen, "eig: empty matrix");
    RMat Am = CMap(A, n, n);
    if (!finite(Am)) return fail(msg, msglen, "eig: matrix has NaN or Inf");
    Eigen::EigenSolver<RMat> es(Am, false);
    if (es.info() != Eigen::Success) return fail(msg, msglen, "eig: eigensolver did not converge");
    for (int i = 0; i < n; i++) {
      re[i] = es.eigenvalues()(i).real();
      im[i] = es.eigenvalues()(i).imag();
    }
    return 0;
  } catch (const std::exception &e) {
    return fail(msg, msglen, e.what());
  }
}
