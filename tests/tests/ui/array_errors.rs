use modia_runtime::model;

model! {
    pub model Rod {
        const N = 3;
        param k = 1.0, G[N] = 2.0;
        var T[N](init = 0.0), y, z;
        equations {
            der(T[1]) = T[4];
            der(T[2:N]) = G .* T[1:2] - T;
            y = T[k];
            z = T;
            for i in N..=1 { der(T[i]) = 0.0; }
            for i in 1..=N { when T[i] > 1.0 && T[i + 1] < 0.5 { reinit(T[i], 0.0); } }
        }
    }
}

model! {
    pub model Scalars {
        param G[2] = 1.0, p = G;
        var x[2](init = [1.0, 2.0, 3.0]);
        equations { der(x) = -x; }
    }
}

model! {
    pub model Products {
        param A[2, 3] = 1.0;
        var x[2](init = 0.0), y[2];
        equations { der(x) = -x; y = A * x; }
    }
}

fn main() {}
