"""Stage 1, the model definition: Model, bodies, parameters with units, inputs, the model-file loader."""
