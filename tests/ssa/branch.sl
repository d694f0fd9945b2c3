// An if on a lifted condition merges both sides with a phi carrying the condition.
color branch(float e = 2)
{
    color c = color(0);
    if (L.z > 0.5)
        c = color(1, 0, 0);
    else
        c = color(0, pow(L.z, e), 0);
    return c;
}
