# Pass 4 candidate (docs/design.md): m5-logistic-64-16-b1024
ann:
  activation: logistic
  hidden_single: 64
  hidden_multi: 16
  batch_size: 1024
