# Pass 4 candidate (docs/design.md): m1-tanh-24-6-b4096
ann:
  activation: tanh
  nonlinear: {hidden_single: 24, hidden_multi: 6, batch_size: 4096, epochs_babble: 25, epochs_refine: 5}
