// The stiffness operator K u = int eps(v) : C : eps(u) (formulation.md §1, §4), matrix-free, and
// the lumped Gauss-Lobatto mass. Templated on the degree inside elastic_operator.cpp; the rest of
// the solver sees this degree-independent interface.
#pragma once

#include <memory>
#include <string>

#include <deal.II/base/symmetric_tensor.h>
#include <deal.II/lac/la_parallel_vector.h>
#include <deal.II/matrix_free/matrix_free.h>

namespace wave::fem {

using Vector = dealii::LinearAlgebra::distributed::Vector<double>;

class ElasticOperator {
public:
    virtual ~ElasticOperator() = default;
    // dst = K src. src's ghost values are read (updated by MatrixFree if not set); dst is
    // zeroed and compressed.
    virtual void vmult(Vector& dst, const Vector& src) const = 0;
    // dst = K src where dst is zero on entry, owned and ghost entries (the time loop's update
    // zeroes K u as it reads it): the same result as vmult without its pass that zeroes dst.
    virtual void vmult_into_zero(Vector& dst, const Vector& src) const { vmult(dst, src); }
    // m_i = rho int phi_i on the Gauss-Lobatto points: the lumped (here exactly diagonal) mass.
    virtual void lumped_mass(Vector& m, double rho) const = 0;
};

// Orthotropic plane-strain stiffness (formulation.md §1) as a rank-4 symmetric tensor:
// C0000 = C11, C0011 = C13, C1111 = C33, C0101 = C55 (x = x1, y = x3).
[[nodiscard]] dealii::SymmetricTensor<4, 2> orthotropic_stiffness(double c11, double c13,
                                                                  double c33, double c55);

// The matrix-free operator of degree p (1..6) on `data` (built with QGaussLobatto<1>(p+1)).
[[nodiscard]] std::unique_ptr<ElasticOperator> make_elastic_operator(
    int degree, const dealii::MatrixFree<2, double>& data, const dealii::SymmetricTensor<4, 2>& c);

// The project's own cell-batched kernel (cell_kernel.hpp) on the cells, DoFs and partition of
// `data` (the same element and Gauss-Lobatto quadrature), `threads` OpenMP threads. nullptr, with
// the reason in why_not, where it does not apply: a degree without an instance, a stiffness not
// orthotropic in the axes, a mesh not of equal axis-aligned rectangles (J not diagonal and
// constant). The caller then uses make_elastic_operator.
[[nodiscard]] std::unique_ptr<ElasticOperator> make_cell_batched_operator(
    int degree, const dealii::MatrixFree<2, double>& data, const dealii::SymmetricTensor<4, 2>& c,
    int threads, std::string& why_not);

}  // namespace wave::fem
