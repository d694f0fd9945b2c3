// Constants fold at compile time with the point semantics: nothing but the product remains.
color fold(color Kd = color(0.5) * 2)
{
    float k = sqrt(4) + pow(2, 3) - mod(7, 3);   // 2 + 8 - 1 = 9
    return Kd * k * max(dot(N, L), 0);
}
