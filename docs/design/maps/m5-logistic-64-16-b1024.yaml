# Pass 4 candidate (docs/design.md): m5-logistic-64-16-b1024
ann:
  activation: logistic
  nonlinear: {hidden_single: 64, hidden_multi: 16, batch_size: 1024, epochs_babble: 25, epochs_refine: 5}
