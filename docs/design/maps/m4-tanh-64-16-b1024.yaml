# Pass 4 candidate (docs/design.md): m4-tanh-64-16-b1024
ann:
  activation: tanh
  hidden_single: 64
  hidden_multi: 16
  batch_size: 1024
