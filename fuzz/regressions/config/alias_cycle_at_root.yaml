&a {model: *a}
