sensors:
  encoder_bits: 4294967300
  seed: 9223372036854775807
