// Best rotation onto a target (Kabsch with the determinant fix): see init_maps.hpp.
#include <Eigen/LU>
#include <Eigen/SVD>

#include <stdexcept>
#include <string>

#include "init_maps.hpp"

namespace sm {

Eigen::Matrix3d best_rotation(const Points& X, const Points& target, const Eigen::VectorXd& weights) {
  if (X.rows() != target.rows() || (weights.size() > 0 && weights.size() != X.rows()))
    throw std::invalid_argument("best_rotation: X has " + std::to_string(X.rows()) + " rows, target " +
                                std::to_string(target.rows()) + ", weights " + std::to_string(weights.size()));
  if (X.rows() == 0 || !X.allFinite() || !target.allFinite()) return Eigen::Matrix3d::Identity();
  // sum_i w_i x_i t_i^T
  const Eigen::Matrix3d H = weights.size() > 0 ? Eigen::Matrix3d(X.transpose() * weights.asDiagonal() * target)
                                               : Eigen::Matrix3d(X.transpose() * target);
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d U = svd.matrixU(), V = svd.matrixV();
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((V * U.transpose()).determinant() < 0) D(2, 2) = -1;  // a rotation, never a reflection
  return V * D * U.transpose();                              // R x_i ~ t_i
}

void rotate_onto(Points& X, const Points& target) {
  const Eigen::Matrix3d R = best_rotation(X, target);
  X = (X * R.transpose()).eval();
}

}  // namespace sm
