color f(float Ks = 0.5)
{
    float k = Ks $ 2;
    return color(k);
}
