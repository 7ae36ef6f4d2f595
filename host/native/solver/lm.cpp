#include "solver/lm.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace dotcal::solver {
namespace {

using Mat66 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using MatC6 = Eigen::Matrix<double, kIntrinsicCount, 6>;
using MatCC = Eigen::Matrix<double, kIntrinsicCount, kIntrinsicCount>;
using VecC = Eigen::Matrix<double, kIntrinsicCount, 1>;

// The dots' rims reach past their centres: the field checked for a pole is
// that much wider (in r^2) than the farthest centre.
constexpr double kFieldMargin = 1.2;

double robust_loss(const SolveOptions &opt, double r2)
{
    const double c = opt.robust_px;
    switch (opt.robust) {
    case RobustLoss::Huber: {
        const double r = std::sqrt(r2);
        return r <= c ? r2 : 2.0 * c * r - c * c;
    }
    case RobustLoss::Cauchy:
        return c * c * std::log1p(r2 / (c * c));
    case RobustLoss::None:
        break;
    }
    return r2;
}

Eigen::Matrix3d skew_matrix(const Eigen::Vector3d &v)
{
    Eigen::Matrix3d m;
    m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
    return m;
}

double dot_weight(const ViewObservations &view, size_t i)
{
    return view.weight.empty() ? 1.0 : view.weight[i];
}

struct Normals {
    MatCC u;
    VecC gc;
    std::vector<VecC> gc_view; // each view's share of gc
    std::vector<MatCC> u_view; // and of u
    std::vector<Mat66> v;
    std::vector<MatC6> w;
    std::vector<Vec6> gp;
    double cost = 0.0, squared = 0.0;
    size_t residuals = 0;
};

double evaluate(const std::vector<ViewObservations> &views, const std::vector<std::vector<Eigen::Vector2d>> &off,
                const SolveOptions &opt, const Intrinsics &k, const std::vector<Pose> &poses, double *squared)
{
    double cost = 0.0, sq = 0.0, r2_max = 0.0;
    for (size_t vi = 0; vi < views.size(); vi++) {
        const ViewObservations &view = views[vi];
        for (size_t i = 0; i < view.board.size(); i++) {
            const Eigen::Vector3d pc =
                poses[vi].rotation * Eigen::Vector3d(view.board[i].x(), view.board[i].y(), 0.0) +
                poses[vi].translation;
            if (!(pc.z() > 0.0))
                return INFINITY;
            r2_max = std::max(r2_max, pc.head<2>().squaredNorm() / (pc.z() * pc.z()));
            const double r2 = dot_weight(view, i) * (view.pixel[i] - project(k, pc) - off[vi][i]).squaredNorm();
            sq += r2;
            cost += robust_loss(opt, r2);
        }
    }
    // A step that puts a pole of the rational model among the dots is no
    // model of a lens, however low its cost.
    if (!denominator_positive(k, kFieldMargin * r2_max))
        return INFINITY;
    if (squared)
        *squared = sq;
    return std::isfinite(cost) ? cost : INFINITY;
}

// NC: how many leading intrinsics can be free (10 for OpenCV's 5-coefficient
// model, whose k4..k6 never move): the per-dot outer products are the cost
// of a step, so they are only formed over those.
template <int NC>
void linearise_n(const std::vector<ViewObservations> &views, const std::vector<std::vector<Eigen::Vector2d>> &off,
                 const SolveOptions &opt, const Intrinsics &k, const std::vector<Pose> &poses, Normals *n)
{
    n->u.setZero();
    n->gc.setZero();
    n->v.assign(views.size(), Mat66::Zero());
    n->w.assign(views.size(), MatC6::Zero());
    n->gp.assign(views.size(), Vec6::Zero());
    n->gc_view.assign(views.size(), VecC::Zero());
    n->u_view.assign(views.size(), MatCC::Zero());
    n->cost = n->squared = 0.0;
    n->residuals = 0;
    JacIntrinsics jc_full;
    Eigen::Matrix<double, 2, 3> jx;
    Eigen::Matrix<double, 2, 6> jp;
    Eigen::Matrix<double, NC, NC> u = Eigen::Matrix<double, NC, NC>::Zero();
    Eigen::Matrix<double, NC, 1> gc = Eigen::Matrix<double, NC, 1>::Zero();
    for (size_t vi = 0; vi < views.size(); vi++) {
        const ViewObservations &view = views[vi];
        Mat66 v = Mat66::Zero();
        Eigen::Matrix<double, NC, 6> w = Eigen::Matrix<double, NC, 6>::Zero();
        Vec6 gp = Vec6::Zero();
        Eigen::Matrix<double, NC, 1> gc_view = Eigen::Matrix<double, NC, 1>::Zero();
        Eigen::Matrix<double, NC, NC> u_view = Eigen::Matrix<double, NC, NC>::Zero();
        for (size_t i = 0; i < view.board.size(); i++) {
            const Eigen::Vector3d rx = poses[vi].rotation * Eigen::Vector3d(view.board[i].x(), view.board[i].y(), 0.0);
            const Eigen::Vector3d pc = rx + poses[vi].translation;
            const Eigen::Vector2d r = view.pixel[i] - project(k, pc, &jc_full, &jx) - off[vi][i];
            const Eigen::Matrix<double, 2, NC> jc = jc_full.template leftCols<NC>();
            // Rotation is updated on the left, R <- exp([d]x) R, so d(pc)/d(d) = -[R X]x.
            jp.leftCols<3>() = -jx * skew_matrix(rx);
            jp.rightCols<3>() = jx;
            const double r2 = dot_weight(view, i) * r.squaredNorm();
            // IRLS weight of rho(w |r|^2): the robust scale applies to the whitened residual.
            const double wt = dot_weight(view, i) * robust_weight(opt, std::sqrt(r2));
            n->squared += r2;
            n->residuals += 2;
            n->cost += robust_loss(opt, r2);
            const Eigen::Matrix<double, 2, NC> wjc = wt * jc;
            const Eigen::Matrix<double, 2, 6> wjp = wt * jp;
            u_view.noalias() += wjc.transpose() * jc;
            gc_view.noalias() += wjc.transpose() * r;
            v.noalias() += wjp.transpose() * jp;
            w.noalias() += wjc.transpose() * jp;
            gp.noalias() += wjp.transpose() * r;
        }
        n->v[vi] = v;
        n->w[vi].template topRows<NC>() = w;
        n->gp[vi] = gp;
        n->gc_view[vi].template head<NC>() = gc_view;
        n->u_view[vi].template topLeftCorner<NC, NC>() = u_view;
        gc += gc_view;
        u += u_view;
    }
    n->u.template topLeftCorner<NC, NC>() = u;
    n->gc.template head<NC>() = gc;
}

void linearise(const std::vector<ViewObservations> &views, const std::vector<std::vector<Eigen::Vector2d>> &off,
               const SolveOptions &opt, const Intrinsics &k, const std::vector<Pose> &poses, Normals *n)
{
    if (opt.model == Model::OpenCV5)
        linearise_n<K3 + 1>(views, off, opt, k, poses, n);
    else
        linearise_n<kIntrinsicCount>(views, off, opt, k, poses, n);
}

void apply_pose_step(const Vec6 &d, Pose *p)
{
    const Eigen::Vector3d w = d.head<3>();
    const double angle = w.norm();
    if (angle > 0.0)
        p->rotation = Eigen::AngleAxisd(angle, w / angle).toRotationMatrix() * p->rotation;
    p->translation += d.tail<3>();
}

// Reduced camera system of the free intrinsics, damped by lambda.
Eigen::MatrixXd reduced_system(const Normals &n, const ParamMap &map, double lambda, Eigen::VectorXd *rhs,
                               std::vector<Mat66> *v_inv)
{
    const Eigen::MatrixXd &p = map.p;
    Eigen::MatrixXd s = p.transpose() * n.u * p;
    *rhs = p.transpose() * n.gc;
    s.diagonal() += lambda * s.diagonal().cwiseMax(1e-12);
    v_inv->resize(n.v.size());
    for (size_t i = 0; i < n.v.size(); i++) {
        Mat66 v = n.v[i];
        v.diagonal() += lambda * v.diagonal().cwiseMax(1e-12);
        (*v_inv)[i] = v.ldlt().solve(Mat66::Identity());
        const Eigen::MatrixXd wf = p.transpose() * n.w[i];
        const Eigen::MatrixXd wv = wf * (*v_inv)[i];
        s.noalias() -= wv * wf.transpose();
        rhs->noalias() -= wv * n.gp[i];
    }
    return s;
}

// The CR2 spread of the views' scores (lm.hpp, BundleStats::view_score_spread).
Eigen::MatrixXd view_score_spread(const Normals &n, const ParamMap &map, const Eigen::MatrixXd &information,
                                  const std::vector<Mat66> &v_inv)
{
    const Eigen::MatrixXd &p = map.p;
    const int m = map.free_count();
    Eigen::MatrixXd spread = Eigen::MatrixXd::Zero(m, m);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> whole(information);
    // Not estimable: empty, never a zero spread that would read as "no correlation".
    if (whole.info() != Eigen::Success || whole.eigenvalues().minCoeff() <= 0.0)
        return Eigen::MatrixXd();
    const Eigen::VectorXd root = whole.eigenvalues().cwiseSqrt();
    const Eigen::MatrixXd half = whole.eigenvectors() * root.asDiagonal() * whole.eigenvectors().transpose();
    const Eigen::MatrixXd half_inv = whole.eigenvectors() * root.cwiseInverse().asDiagonal() * whole.eigenvectors().transpose();
    // A view can pull a direction of the fit all the way to itself; capping its
    // leverage at 0.99 bounds the correction at 10x.
    constexpr double kMaxLeverage = 0.99;
    for (size_t i = 0; i < n.v.size(); i++) {
        const Eigen::MatrixXd wf = p.transpose() * n.w[i];
        const Eigen::MatrixXd own = p.transpose() * n.u_view[i] * p - wf * v_inv[i] * wf.transpose();
        const Eigen::VectorXd e = p.transpose() * n.gc_view[i] - wf * (v_inv[i] * n.gp[i]);
        Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> lev(half_inv * own * half_inv);
        const Eigen::VectorXd factor =
            (Eigen::VectorXd::Ones(m) - lev.eigenvalues().cwiseMax(0.0).cwiseMin(kMaxLeverage)).cwiseSqrt().cwiseInverse();
        const Eigen::VectorXd corrected =
            half * (lev.eigenvectors() * (factor.asDiagonal() * (lev.eigenvectors().transpose() * (half_inv * e))));
        spread.noalias() += corrected * corrected.transpose();
    }
    return spread;
}

BundleUncertainty uncertainty_at_minimum(const Normals &n, const ParamMap &map)
{
    BundleUncertainty u;
    std::vector<Mat66> v_inv;
    Eigen::VectorXd rhs;
    const Eigen::MatrixXd information = reduced_system(n, map, 0.0, &rhs, &v_inv);
    u.view_score_spread = view_score_spread(n, map, information, v_inv);
    Eigen::FullPivLU<Eigen::MatrixXd> lu(information);
    if (!lu.isInvertible())
        return u;
    u.information_inverse = lu.inverse();
    for (size_t i = 0; i < n.v.size(); i++) {
        const Eigen::MatrixXd wv = map.p.transpose() * n.w[i] * v_inv[i]; // m x 6
        u.pose_inverse.push_back(v_inv[i] + wv.transpose() * u.information_inverse * wv);
    }
    return u;
}

} // namespace

double robust_weight(const SolveOptions &opt, double r)
{
    const double c = opt.robust_px;
    switch (opt.robust) {
    case RobustLoss::Huber:
        return r <= c ? 1.0 : c / r;
    case RobustLoss::Cauchy:
        return 1.0 / (1.0 + r * r / (c * c));
    case RobustLoss::None:
        break;
    }
    return 1.0;
}

BundleStats bundle_adjust(const std::vector<ViewObservations> &views,
                          std::vector<std::vector<Eigen::Vector2d>> *offsets, const ParamMap &map,
                          const SolveOptions &opt, Intrinsics *k, std::vector<Pose> *poses, const OffsetUpdate &update,
                          BundleUncertainty *uncertainty)
{
    BundleStats st;
    Normals n;
    double offset_change = update ? update(*k, *poses, offsets) : 0.0;
    linearise(views, *offsets, opt, *k, *poses, &n);
    double lambda = opt.initial_lambda;
    std::vector<Mat66> v_inv;
    Eigen::VectorXd rhs;
    int it = 0;
    for (; it < opt.max_iterations; it++) {
        bool accepted = false, small = false;
        for (int tries = 0; tries < 12 && !accepted; tries++) {
            const Eigen::MatrixXd s = reduced_system(n, map, lambda, &rhs, &v_inv);
            const Eigen::VectorXd dq = s.ldlt().solve(rhs);
            if (!dq.allFinite()) {
                lambda *= 10.0;
                continue;
            }
            Intrinsics k_new = *k + map.p * dq;
            std::vector<Pose> p_new = *poses;
            const Eigen::MatrixXd &p = map.p;
            for (size_t i = 0; i < views.size(); i++) {
                const Vec6 dp = v_inv[i] * (n.gp[i] - n.w[i].transpose() * (p * dq));
                apply_pose_step(dp, &p_new[i]);
            }
            const double cost = evaluate(views, *offsets, opt, k_new, p_new, nullptr);
            if (cost < n.cost) {
                // A decrease this small cannot move any projection by more than ~1e-7 px.
                small = n.cost - cost <= std::max(opt.relative_tolerance * n.cost, 1e-14 * double(n.residuals));
                *k = k_new;
                *poses = p_new;
                if (update)
                    offset_change = update(*k, *poses, offsets);
                linearise(views, *offsets, opt, *k, *poses, &n);
                lambda = std::max(lambda * 0.2, 1e-12);
                accepted = true;
            } else {
                lambda *= 8.0;
            }
        }
        // No step lowers the cost: at the minimum to machine precision.
        if ((!accepted || small) && offset_change < opt.offset_tolerance_px) {
            st.converged = true;
            break;
        }
    }
    st.iterations = it + 1;
    st.cost = n.cost;
    st.squared_sum = n.squared;
    if (uncertainty)
        *uncertainty = uncertainty_at_minimum(n, map);
    return st;
}

} // namespace dotcal::solver
