// Matrix-free kernels of the stiffness and the lumped mass, after deal.II's step-48 pattern:
// FEEvaluation on the Gauss-Lobatto points of each cell, sum factorisation, no matrix stored.
#include "elastic_operator.h"

#include <stdexcept>
#include <string>

#include <deal.II/matrix_free/fe_evaluation.h>

namespace wave::fem {

using dealii::VectorizedArray;

dealii::SymmetricTensor<4, 2> orthotropic_stiffness(double c11, double c13, double c33,
                                                    double c55) {
    dealii::SymmetricTensor<4, 2> c;
    c[0][0][0][0] = c11;
    // SymmetricTensor stores only the minor symmetries (ij)(kl); the major symmetry
    // C0011 = C1100, which makes K symmetric, is set by hand.
    c[0][0][1][1] = c13;
    c[1][1][0][0] = c13;
    c[1][1][1][1] = c33;
    c[0][1][0][1] = c55;  // and C0110 = C1001 = C1010: sigma01 = 2 C55 eps01
    return c;
}

namespace {

template <int p>
class MatrixFreeElasticOperator final : public ElasticOperator {
public:
    // n_q_points_1d = p + 1 Gauss-Lobatto points: the quadrature that makes the mass diagonal.
    using Evaluation = dealii::FEEvaluation<2, p, p + 1, 2, double>;

    MatrixFreeElasticOperator(const dealii::MatrixFree<2, double>& data,
                              const dealii::SymmetricTensor<4, 2>& c)
        : data_(data) {
        for (unsigned i = 0; i < 2; ++i)
            for (unsigned j = 0; j < 2; ++j)
                for (unsigned k = 0; k < 2; ++k)
                    for (unsigned l = 0; l < 2; ++l) c_[i][j][k][l] = c[i][j][k][l];
    }

    void vmult(Vector& dst, const Vector& src) const override {
        data_.cell_loop(&MatrixFreeElasticOperator::apply_cells, this, dst, src, true);
    }

    void lumped_mass(Vector& m, double rho) const override {
        Vector dummy;
        data_.initialize_dof_vector(dummy);
        const auto cells = [rho](const dealii::MatrixFree<2, double>& data, Vector& dst,
                                 const Vector&, const std::pair<unsigned, unsigned>& range) {
            Evaluation phi(data);
            dealii::Tensor<1, 2, VectorizedArray<double>> one;
            one[0] = rho;
            one[1] = rho;
            for (unsigned cell = range.first; cell < range.second; ++cell) {
                phi.reinit(cell);
                for (unsigned q = 0; q < phi.n_q_points; ++q) phi.submit_value(one, q);
                phi.integrate(dealii::EvaluationFlags::values);
                phi.distribute_local_to_global(dst);
            }
        };
        data_.template cell_loop<Vector, Vector>(cells, m, dummy, true);
    }

private:
    // sigma = C : eps(u) at each quadrature point, then int sigma : eps(v) (formulation.md §1).
    void apply_cells(const dealii::MatrixFree<2, double>& data, Vector& dst, const Vector& src,
                     const std::pair<unsigned, unsigned>& range) const {
        Evaluation phi(data);
        for (unsigned cell = range.first; cell < range.second; ++cell) {
            phi.reinit(cell);
            phi.gather_evaluate(src, dealii::EvaluationFlags::gradients);
            for (unsigned q = 0; q < phi.n_q_points; ++q)
                phi.submit_symmetric_gradient(c_ * phi.get_symmetric_gradient(q), q);
            phi.integrate_scatter(dealii::EvaluationFlags::gradients, dst);
        }
    }

    const dealii::MatrixFree<2, double>& data_;
    dealii::SymmetricTensor<4, 2, VectorizedArray<double>> c_;
};

}  // namespace

std::unique_ptr<ElasticOperator> make_elastic_operator(int degree,
                                                       const dealii::MatrixFree<2, double>& data,
                                                       const dealii::SymmetricTensor<4, 2>& c) {
    // FEEvaluation needs the degree at compile time: one instantiation per supported degree.
    switch (degree) {
        case 1: return std::make_unique<MatrixFreeElasticOperator<1>>(data, c);
        case 2: return std::make_unique<MatrixFreeElasticOperator<2>>(data, c);
        case 3: return std::make_unique<MatrixFreeElasticOperator<3>>(data, c);
        case 4: return std::make_unique<MatrixFreeElasticOperator<4>>(data, c);
        case 5: return std::make_unique<MatrixFreeElasticOperator<5>>(data, c);
        case 6: return std::make_unique<MatrixFreeElasticOperator<6>>(data, c);
        default: break;
    }
    throw std::invalid_argument("fem.degree: " + std::to_string(degree) + " is not in 1..6");
}

}  // namespace wave::fem
