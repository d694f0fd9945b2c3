// `?:` is a branch: each side is computed only where it is taken, merged by a phi.
color ternary()
{
    float x = L.z > 0 ? sqrt(L.z) : 0;
    return L.x > L.y ? color(x) : x * 2;
}
