model: &a {x: *a}
