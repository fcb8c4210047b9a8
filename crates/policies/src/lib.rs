//! The paper's addressing policies (Neutral, Balancing, Community; hard and soft), Louvain and the evaluation metrics. No I/O.
