//! Adaptive quadrature. PENDING (kernel helper).
