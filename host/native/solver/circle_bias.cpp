#include "solver/circle_bias.hpp"

#include <Eigen/Dense>
#include <cmath>

namespace dotcal::solver {

RimSamples::RimSamples(int count) : unit(size_t(count))
{
    for (int i = 0; i < count; i++) {
        const double a = 2.0 * M_PI * i / count;
        unit[size_t(i)] = Eigen::Vector2d(std::cos(a), std::sin(a));
    }
}

namespace {

// Conic A x^2 + B xy + C y^2 + D x + E y = 1 in coordinates centred on the
// points' mean and scaled to unit RMS radius: the emulator's truth and the
// detector fit the same way, and for a curve that is not exactly an ellipse
// (a distorted rim) this normalisation decides where the centre lands.
bool conic_centre(const Eigen::Vector2d *pts, size_t n, Eigen::Vector2d *centre)
{
    Eigen::Vector2d origin = Eigen::Vector2d::Zero();
    for (size_t i = 0; i < n; i++)
        origin += pts[i];
    origin /= double(n);
    double scale2 = 0.0;
    for (size_t i = 0; i < n; i++)
        scale2 += (pts[i] - origin).squaredNorm();
    if (!(scale2 > 0.0))
        return false;
    const double inv_s = 1.0 / std::sqrt(scale2 / double(n));
    // The normal matrix holds the moments of x^a y^b up to degree 4.
    double m[5][5] = {}; // m[a][b] = sum x^a y^b, a + b <= 4
    for (size_t i = 0; i < n; i++) {
        const double x = (pts[i].x() - origin.x()) * inv_s, y = (pts[i].y() - origin.y()) * inv_s;
        double xa = 1.0;
        for (int a = 0; a <= 4; a++) {
            double t = xa;
            for (int b = 0; a + b <= 4; b++) {
                m[a][b] += t;
                t *= y;
            }
            xa *= x;
        }
    }
    // Unknowns A B C D E multiply x^2, xy, y^2, x, y.
    static const int ex[5][2] = {{2, 0}, {1, 1}, {0, 2}, {1, 0}, {0, 1}};
    Eigen::Matrix<double, 5, 5> ata;
    Eigen::Matrix<double, 5, 1> atb;
    for (int i = 0; i < 5; i++) {
        for (int j = 0; j < 5; j++)
            ata(i, j) = m[ex[i][0] + ex[j][0]][ex[i][1] + ex[j][1]];
        atb[i] = m[ex[i][0]][ex[i][1]];
    }
    const Eigen::Matrix<double, 5, 1> c = ata.ldlt().solve(atb);
    const double det = 4.0 * c[0] * c[2] - c[1] * c[1];
    if (!(det > 0.0))
        return false;
    const Eigen::Vector2d q((c[1] * c[4] - 2.0 * c[2] * c[3]) / det, (c[1] * c[3] - 2.0 * c[0] * c[4]) / det);
    *centre = origin + q / inv_s;
    return centre->allFinite();
}

} // namespace

bool fit_conic_centre(const std::vector<Eigen::Vector2d> &pts, Eigen::Vector2d *centre)
{
    return pts.size() >= 5 && conic_centre(pts.data(), pts.size(), centre);
}

bool contour_centre_offset(const Intrinsics &k, const Pose &pose, const Eigen::Vector2d &centre_mm, double radius_mm,
                           const RimSamples &rim, Eigen::Vector2d *offset)
{
    const Eigen::Vector3d c = pose.rotation * Eigen::Vector3d(centre_mm.x(), centre_mm.y(), 0.0) + pose.translation;
    if (!(c.z() > 0.0))
        return false;
    const Eigen::Vector3d ax = pose.rotation.col(0) * radius_mm, ay = pose.rotation.col(1) * radius_mm;
    thread_local std::vector<Eigen::Vector2d> img;
    img.resize(rim.unit.size());
    for (size_t i = 0; i < rim.unit.size(); i++) {
        const Eigen::Vector3d p = c + ax * rim.unit[i].x() + ay * rim.unit[i].y();
        if (!(p.z() > 0.0))
            return false;
        img[i] = project(k, p);
    }
    const Eigen::Vector2d proj = project(k, c);
    Eigen::Vector2d centre;
    if (!conic_centre(img.data(), img.size(), &centre))
        return false;
    *offset = centre - proj;
    return true;
}

} // namespace dotcal::solver
