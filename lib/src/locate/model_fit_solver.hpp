#pragma once
// model_fit's Levenberg-Marquardt solver on the model of model_fit_model.hpp. Private.

#include "locate/model_fit_model.hpp"

namespace circlecal::model_fit_detail {

// ---------------------------------------------------------------------------------------
// Levenberg-Marquardt from *x. Converged when a step changes no geometry or blur parameter
// by more than 10% of its standard error (estimated from the residual) or 1e-8. When the
// iterations run out on a fit that creeps (a mis-specified model: large residuals), it
// counts as converged if its last steps were below kSettledPx.
//
// H (J^T J) is recomputed ("full" evaluation) at the start, after a step larger than
// kRefreshPx * max(1, 2σ), and after 4 steps without; otherwise the last one is re-used
// (rescaled for the blur, see rescaled_for_blur) with the exact gradient of each evaluation:
// a relative error e in H only slows convergence to a rate ~e per step, and J varies on the
// scale of the edge width (~1 px or 2σ), so such a step changes H by ~1%. The final step,
// below tolerance, is taken without evaluating it.
//
// A refit (the same dot from the last fit's result, its pixels changed by the clutter mask)
// passes the last fit's H in *curvature: the start then re-uses it like any step below
// kRefreshPx (its gradient is exact, so the refit still converges to its own minimum). A
// refit starts near its minimum and a few changed pixels of thousands change H by about
// their share, so its path, not its minimum, changes: centres moved by at most 4.3e-5 px
// on bench/locator_check, the rendered scenes and the photographs of ../shared.
// *curvature returns the H of the fit's last full evaluation.
//
// With a predicted stop (when the blur σ(t) is at least predicted_stop_sigma; infinity
// turns it off), a step is also the last when the next one is predicted to be tiny:
// the fit converges linearly (rate ρ = this step / the last accepted one, in units of the
// tolerances; ~0.01-0.03 at r = 20), so the next step is ~ρ times this one. It is taken
// without evaluating it when ρ < 0.1 and the predicted next step is below kPredictedTol of
// every tolerance and below kPredictedPx in the geometry: the result is then within about
// that of the full fit's (which would evaluate once more and take that next step).
constexpr double kSettledPx = 2e-4;
constexpr double kRefreshPx = 0.01;
constexpr double kPredictedTol = 0.25;
constexpr double kPredictedPx = 2e-5;

// The largest of the shape parameters' steps in units of their tolerances.
inline double scaled_step(const Params& delta, const Eigen::Matrix<double, kNumShape, 1>& tol) {
  return (delta.head<kNumShape>().cwiseAbs().array() / tol.array()).maxCoeff();
}

// The t column of J is k dB/dσ · dσ/dt, with dσ/dt = σ³/t changing much faster than
// dB/dσ once the blur is resolved (σ >~ 0.6 px): H computed at t_at, rescaled to t.
inline ParamMatrix rescaled_for_blur(const ParamMatrix& H, double t_at, double t) {
  constexpr double kResolved = 0.25;  // t at σ = 0.6
  if (!(t_at > kResolved) || !(t > kResolved)) return H;
  const double s_at = sigma_of_t(t_at), s = sigma_of_t(t);
  const double f = (s * s * s / t) / (s_at * s_at * s_at / t_at);
  ParamMatrix out = H;
  out.row(kT) *= f;
  out.col(kT) *= f;
  return out;
}
// The light model of a fit (LocatorOptions::light, resolved per dot by model_fit.cpp):
//   even:   h and k constant, the four slopes held at 0;
//   affine: background and contrast each affine over the fit disc (six parameters);
//   tied:   one affine gain L = 1 + gx u + gy v on both, I = L (h + k B), as illumination
//           (vignetting, a light ramp, a tone curve of it) makes them: (hx, hy, kx, ky) =
//           (h gx, h gy, k gx, k gy). Steps are solved in (shape, h, k, gx, gy), Gauss-Newton
//           through the chain rule (J_q = J_x dx/dq), and mapped back exactly.

// Levenberg-Marquardt's damping: each diagonal element grown by lambda times itself.
inline ParamMatrix damped(ParamMatrix H, double lambda) {
  for (int i = 0; i < kNumParams; ++i) H(i, i) += lambda * std::max(H(i, i), 1e-12);
  return H;
}

// The tied light's gains (gx, gy) of a parameter vector whose slopes are tied (or zero),
// read from the larger of h and k.
inline Eigen::Vector2d tied_gains(const Params& p) {
  const bool by_k = std::abs(p[kK]) >= std::abs(p[kH]);
  const double d = by_k ? p[kK] : p[kH];
  if (d == 0.0) return Eigen::Vector2d::Zero();
  return Eigen::Vector2d(by_k ? p[kKx] : p[kHx], by_k ? p[kKy] : p[kHy]) / d;
}

// The damped step from p for the tied light: solved in q = (shape, h, k, gx, gy) (gx, gy in
// the slots of hx, hy; those of kx, ky decoupled), returned in x's terms.
inline Params tied_light_step(const Params& p, const ParamMatrix& H, const Params& g, double lambda) {
  const Eigen::Vector2d gain = tied_gains(p);
  ParamMatrix T = ParamMatrix::Zero();  // dx/dq
  for (int i = 0; i < kHx; ++i) T(i, i) = 1.0;
  T(kHx, kH) = gain.x();
  T(kHx, kHx) = p[kH];
  T(kHy, kH) = gain.y();
  T(kHy, kHy) = p[kH];
  T(kKx, kK) = gain.x();
  T(kKx, kHx) = p[kK];
  T(kKy, kK) = gain.y();
  T(kKy, kHy) = p[kK];
  ParamMatrix Hq = T.transpose() * H * T;
  Params gq = T.transpose() * g;
  for (int i = kKx; i <= kKy; ++i) {
    Hq.row(i).setZero();
    Hq.col(i).setZero();
    Hq(i, i) = 1.0;
    gq[i] = 0.0;
  }
  const Params dq = damped(Hq, lambda).ldlt().solve(-gq);
  const double h = p[kH] + dq[kH], k = p[kK] + dq[kK];
  const Eigen::Vector2d new_gain = gain + Eigen::Vector2d(dq[kHx], dq[kHy]);
  Params x = p + dq;
  x[kHx] = h * new_gain.x();
  x[kHy] = h * new_gain.y();
  x[kKx] = k * new_gain.x();
  x[kKy] = k * new_gain.y();
  return x - p;
}

// H (J^T J) of a full evaluation and the blur parameter t it was computed at.
struct Curvature {
  ParamMatrix H = ParamMatrix::Zero();
  double t = 0.0;
  bool valid = false;
};

template <typename OutOfBounds>
inline bool levenberg_marquardt(Model* model, const std::vector<Span>& spans, const OutOfBounds& out_of_bounds,
                         int max_iterations, LightModel light, double predicted_stop_sigma, Params* x_io,
                         Evaluation* ev_out, Curvature* curvature) {
  Params x = *x_io;
  std::size_t n_pixels = 0;
  for (const Span& s : spans) n_pixels += static_cast<std::size_t>(s.x_end - s.x_begin);
  // Even light: the four slopes stay where they are (0), their rows and columns decoupled.
  const auto evaluate = [&](const Params& at, bool full, Evaluation* e) {
    model->evaluate(spans, at, full, e);
    if (light != LightModel::even) return;
    for (int i = kHx; i <= kKy; ++i) {
      e->g[i] = 0.0;
      if (!e->has_normal) continue;
      e->H.row(i).setZero();
      e->H.col(i).setZero();
      e->H(i, i) = 1.0;
    }
  };
  Evaluation ev;
  Curvature& at = *curvature;  // H where it was last computed (a refit's: its fit's), at t = at.t
  const bool carried = at.valid;
  evaluate(x, !carried, &ev);
  if (!carried) at = Curvature{ev.H, x[kT], true};
  ParamMatrix H = carried ? rescaled_for_blur(at.H, at.t, x[kT]) : at.H;
  int since_full = carried ? 1 : 0;
  const auto tolerances = [&](double cost) {
    const double sigma2 = cost / std::max<double>(1.0, static_cast<double>(n_pixels) - kNumParams);
    const ParamMatrix cov = H.ldlt().solve(ParamMatrix::Identity());
    Eigen::Matrix<double, kNumShape, 1> tol;
    for (int i = 0; i < kNumShape; ++i) {
      const double se = std::sqrt(std::max(0.0, sigma2 * cov(i, i)));
      tol[i] = std::isfinite(se) ? std::max(1e-8, 1e-1 * se) : 1e-8;
    }
    return tol;
  };
  Eigen::Matrix<double, kNumShape, 1> tol = tolerances(ev.cost);
  double lambda = 1e-6;
  bool converged = false;
  double last_accepted_step = std::numeric_limits<double>::infinity();
  double last_scaled = std::numeric_limits<double>::infinity();  // scaled_step of the last step, if accepted
  for (int it = 0; it < max_iterations && !converged; ++it) {
    Params delta;
    if (light == LightModel::tied) {
      delta = tied_light_step(x, H, ev.g, lambda);
    } else {
      delta = damped(H, lambda).ldlt().solve(-ev.g);
    }
    if (!delta.allFinite()) {
      lambda *= 10.0;
      if (lambda > 1e12) break;
      continue;
    }
    const bool small = (delta.head<kNumShape>().cwiseAbs().array() < tol.array()).all();
    const double step = delta.head<5>().cwiseAbs().maxCoeff();
    const double scaled = scaled_step(delta, tol);
    const double rate = scaled / last_scaled;  // 0 (no prediction) after a rejected step
    const bool predicted_stop = sigma_of_t(x[kT]) >= predicted_stop_sigma;
    const bool next_small = predicted_stop && rate > 0.0 && rate < 0.1 && scaled * rate < kPredictedTol &&
                            step * rate < kPredictedPx;
    const Params x_new = x + delta;
    if (small || next_small) {
      // Within tolerance of the minimum (or the next step predicted well within it): take
      // the step without evaluating it (inside the bounds unless x is on one).
      if (!out_of_bounds(x_new)) x = x_new;
      converged = true;
      break;
    }
    bool accepted = false;
    if (!out_of_bounds(x_new)) {
      Evaluation ev_new;
      const double sigma = sigma_of_t(x[kT]);
      const bool full = step > kRefreshPx * std::max(1.0, 2.0 * sigma) || since_full >= 4;
      evaluate(x_new, full, &ev_new);
      if (std::isfinite(ev_new.cost) && ev_new.cost <= ev.cost) {
        x = x_new;
        ev = ev_new;
        accepted = true;
        last_accepted_step = step;
        last_scaled = scaled;
        lambda = std::max(lambda * 0.1, 1e-12);
        if (ev.has_normal) {
          H = at.H = ev.H;
          at.t = x[kT];
          since_full = 0;
        } else {
          H = rescaled_for_blur(at.H, at.t, x[kT]);
          ++since_full;
        }
        tol = tolerances(ev.cost);
      }
    }
    if (!accepted) {
      last_scaled = std::numeric_limits<double>::infinity();
      lambda *= 10.0;
      if (lambda > 1e12) break;
    }
  }
  if (!converged && lambda <= 1e-3 && last_accepted_step < kSettledPx) converged = true;
  *x_io = x;
  *ev_out = ev;
  return converged;
}


}  // namespace circlecal::model_fit_detail
