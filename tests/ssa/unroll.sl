// A loop with constant bounds is unrolled; its counter folds into constants.
color unroll()
{
    float sum = 0;
    for (float i = 1; i <= 3; i += 1)
        sum += i * L.z;
    return color(sum);
}
