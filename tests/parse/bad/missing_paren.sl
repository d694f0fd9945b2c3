color f(color Kd = color(0.8))
{
    if (dot(N, L) > 0 {
        return Kd / PI;
    }
    return color(0);
}
