"""The HTTP contract: request and response models, error bodies and the request limits."""
