def predict_with_uncertainty(*a, **k):
    raise NotImplementedError


def unstable_probability(*a, **k):
    raise NotImplementedError
