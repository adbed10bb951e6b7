# Pass 4 candidate (docs/design.md): m2-tanh-32-8-b4096
ann:
  activation: tanh
  nonlinear: {hidden_single: 32, hidden_multi: 8, batch_size: 4096, epochs_babble: 25, epochs_refine: 5}
